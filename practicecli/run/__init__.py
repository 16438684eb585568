"""Running a run: the torch device (``devices``), what the engine reports
(``progress``), signals (``interrupts``), fault injection for the tests (``faults``),
checkpoint files and when to write them (``checkpoints``), counters and rows
(``records``), the one engine for every schedule (``engine``) and its evaluation
episodes (``evaluation``), one run in a store
(``runner``), what a run costs (``costs``), and where runs go: what a worker does
(``workers``), here or in local worker processes (``executors``), on Ray
(``ray_executor``).

May import: ``practicecli.errors``, ``specs``, ``envs``, ``results``, ``agent``.
"""
