"""What a run is, as data: the typed frozen ``RunSpec`` and its content hash (``config``),
``--set`` (``overrides``), the named readings of the thesis's open settings
(``readings``), the thesis's own numbers (``paper``), the shrunk profiles and
``resolve`` (``profiles``), the four methods as phase schedules (``methods``) and the
named method variants (``variants``).

May import: ``practicecli.errors`` only. Nothing here touches torch, a file or an
environment.
"""
