"""Pictures and pages: plot functions, axes in and axes out (``plots``), a figure id
drawn from the store into files (``figures``), where each file came from (``origin``),
the report as one web page (``html_report``) and a headless browser's view of it
(``browser``).

May import: every layer below: ``errors``, ``specs``, ``envs``, ``results``, ``agent``,
``run``, ``thesis``.
"""
