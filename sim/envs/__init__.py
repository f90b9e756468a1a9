"""Gymnasium task adapters, one file per task, registered under the ``mjpath/`` namespace."""
