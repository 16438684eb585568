"""The results store and what reads and writes it: atomic writes and checked reads
(``files``), the commit and versions a run was made with (``provenance``), the run
directory, its typed manifest and the store (``store``), the files' hashes and
``practice verify`` (``integrity``), export and import of finished runs (``bank``),
TensorBoard scalars (``tblog``), statistics over seeds (``stats``) and the one
markdown-table builder (``markdown``).

May import: ``practicecli.errors``, ``practicecli.specs``.
"""
