"""Imitation of exact experts: GridNav (2-D, the A* expert) and the UAV lattice (3-D).

Both learners fit an MLP to expert moves with one supervised loop and improve it
with DAgger (Ross, Gordon, Bagnell, AISTATS 2011). Modules, each named for what it
holds (import from them; this package re-exports nothing):

* :mod:`learning.imitation.fit` -- the supervised loop shared by both
  (:class:`~learning.imitation.fit.BCConfig`, :func:`~learning.imitation.fit.fit_policy`).
* :mod:`learning.imitation.gridnav` -- ``mjpath/GridNav-v0``: ``data`` (A* expert,
  datasets, split by map), ``policy`` (the network, its checkpoint, the
  ``learning.evaluation.harness.Policy`` adapter), ``train`` (BC, DAgger, the experiment),
  ``eval`` (held-out-map metrics of any navigator), ``dqn`` (the DQN row of the
  comparison, scored by the same metrics).
* :mod:`learning.imitation.uav` -- ``mjpath/UavSensor-v0``: ``policy`` (features,
  network, the memory policy, DQN export), ``data`` (lattice expert, seeds, rollouts),
  ``train`` (BC, DAgger), ``eval`` (held-out-scene metrics).

Every checkpoint written here loads through :func:`learning.evaluation.policies.load_policy`,
so ``mjpath evaluate --checkpoint`` and ``mjpath render --checkpoint`` take it.
"""
