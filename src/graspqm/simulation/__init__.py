"""Physics executions of candidate grasps in pybullet (issue 5).

- :mod:`.protocol`: the protocol's parameters (:class:`Protocol`), outcomes, failure modes;
- :mod:`.controller`: the physics closing controller, following the hand's closing rule (:mod:`graspqm.planning.closing_rule`);
- :mod:`.world`: the pybullet world of a shard (table, object, floating hand);
- :mod:`.execute`: one execution (:func:`execute`);
- :mod:`.shard`: a shard of executions (:func:`run_shard`) and the gather (:func:`gather`).

The protocol as simulated is described in ``docs/simulation.md``.
"""

from .controller import ClosingController, make_controller
from .execute import Trial, clear_travel, execute
from .protocol import EXCLUDED_MODES, FAILURE_MODES, OUTCOMES, UNSTABLE_MODES, Protocol
from .shard import EXECUTION_COLUMNS, gather, run_shard, shard_candidates
from .world import World

__all__ = [
    "EXCLUDED_MODES", "EXECUTION_COLUMNS", "FAILURE_MODES", "OUTCOMES", "UNSTABLE_MODES",
    "ClosingController", "Protocol", "Trial", "World", "clear_travel", "execute", "gather", "make_controller", "run_shard",
    "shard_candidates",
]
