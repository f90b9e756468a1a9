"""The DQN and everything only it uses: config, collectors, replay buffers, the TD step,
networks, shaping, symmetry, expert labels, the episode memory, the training log, presets.
Imports sim, learning.experiments' run files, learning.env_ids.
"""
