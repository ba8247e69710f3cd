"""The simulation stages (``workflow/rules/simulate.smk``): execute a shard, gather the shards.

Their entry points still live in :mod:`graspqm.simulation.shard`, which is being changed
apart from this package; they are named here so that every workflow script calls
``graspqm.stages``.
"""

from ..simulation.shard import run_gather, run_simulate_shard

__all__ = ["run_gather", "run_simulate_shard"]
