"""PQN, the vectorized Q-learner: config, its envs (the batched UavGrid env or a
SyncVectorEnv), Q(lambda) returns, the training loop, presets. No replay, no target network.
Imports learning.dqn (network, shaping, symmetry), learning.experiments (run files), sim.
"""
