"""The DQN agent and its arithmetic: the Nature-DQN torso and its heads
(``networks``), the TD target, Huber and the practice loss (``losses``), ε
(``schedules``), the uint8 replay (``replay``), the DQN step, compiled or eager
(``update``), plain values for checkpoints (``plain``) and the agent itself, with its
networks, optimizers, memories, RNGs and every step that changes them (``learner``).

May import: ``practicecli.errors``, ``practicecli.specs``, ``practicecli.envs``,
``practicecli.results``.
"""
