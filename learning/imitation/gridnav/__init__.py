"""GridNav imitation: see :mod:`learning.imitation` for the module map."""
