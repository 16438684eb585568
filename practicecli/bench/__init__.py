"""``practice bench ...``: how fast each hot path runs (``speed``: replay sampling,
practice updates, training steps), this machine's rates for the estimates
(``calibrate``), the DQN update against its arithmetic (``update``) and peak memory
(``memory``).

May import: every layer below ``cli``.
"""
