"""From runs to the thesis's numbers: every figure and table id as data
(``experiments``), curves and per-method metrics (``analysis``), the optimal policy's
return under a reading (``oracle``), the conv-3 activation comparison (``similarity``),
the claims and their rules (``claims``, ``attribution``, ``atari100k``), the rules'
arithmetic (``judging``), judging the claims (``report``), seed aggregates
(``aggregate``) and the readings study (``evidence``).

May import: every layer below ``look``: ``errors``, ``specs``, ``envs``, ``results``,
``agent``, ``run``.
"""
