"""mjpath's command line: ``mjpath <verb>`` (see :mod:`mjpath.cli`).

The library lives in ``sim`` (physics and tasks), ``learning`` (learners,
evaluation, experiments) and ``planners`` (MuJoCo-free planners); this package
only parses arguments and calls them. Layering: mjpath -> learning -> sim -> planners.
"""
