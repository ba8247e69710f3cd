"""What an execution can come to: outcomes, failure modes and the exclusion policies.

The vocabulary of the executions table (``outcome``, ``failure_mode``) and of the labels
built from it; pure (no pybullet), so the labels, the figures and the ``graspqm``
command use it without loading the physics. ``docs/simulation.md`` ("One execution, step
by step" and "Exclusion policies") says when each mode is recorded.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

OUTCOMES = ("stable", "unstable", "excluded")

#: failure_mode of an excluded execution: the paper's protocol exceptions and a broken simulation.
EXCLUDED_MODES = (
    "infeasible_pose",           # the candidate is infeasible with the object in this stable pose: no physics
    "object_moved_before_grasp",  # the object does not rest in the stable pose before the hand comes
    "approach_collision",        # the hand hits (moves, touches early) the object on the approach
    "table_collision",           # the hand hits the table on the approach (pose noise)
    "dropped_while_closing",     # the object topples or falls while the hand closes
    "unstable_simulation",       # NaN, runaway velocity, deep penetration, object leaves the workspace
)
#: failure_mode of an unstable execution.
UNSTABLE_MODES = (
    "slipped_during_lift",  # the object left the hand while it lifted
    "dropped_during_hold",  # the object left the hand during the hold
    "not_lifted",           # the hand went up, the object stayed (touching the table, or not risen)
    "dropped_during_tilt",  # the object left the hand while the palm turned (gravity-tilt perturbation)
)
FAILURE_MODES = EXCLUDED_MODES + UNSTABLE_MODES

#: Protocol steps, in order (the ``failure_phase``, ``last_phase`` values of an execution that ran physics).
PHASES = ("settle", "approach", "close", "squeeze", "lift", "tilt", "hold")

#: Paper exceptions a *noisy* trial runs on through (``run_on_collisions``): under the ``outcome``
#: exclusion policy such a trial is scored by its final state (``final_outcome``).
RUN_ON_MODES = ("approach_collision", "table_collision")
#: Excluded under every policy: no grasp was tried (``infeasible_pose``, ``object_moved_before_grasp``)
#: or the physics broke (``unstable_simulation``).
ALWAYS_EXCLUDED = ("infeasible_pose", "object_moved_before_grasp", "unstable_simulation")
#: ``simulation.exclusion_policy`` values (docs/simulation.md, "Exclusion policies").
EXCLUSION_POLICIES = ("paper", "outcome")


def policy_outcome(outcome, failure_mode, final_outcome, nominal, policy: str):
    """The outcome an execution votes with under an exclusion policy (arrays or scalars).

    ``paper``: the recorded ``outcome`` (the paper's exceptions excluded: approach and table
    collisions, the object unstable before the grasp or falling while the hand closes).
    ``outcome``: a noisy trial that touched on the way is scored by its final state
    (``final_outcome``, the trial ran on), ``dropped_while_closing`` is ``unstable``; only
    collisions of the nominal (planned) pose and :data:`ALWAYS_EXCLUDED` stay excluded.
    """
    if policy not in EXCLUSION_POLICIES:
        raise InputError(None, f"unknown exclusion policy {policy!r}; known: {list(EXCLUSION_POLICIES)}",
                         key="simulation.exclusion_policy")
    outcome = np.asarray(outcome, dtype=object)
    if policy == "paper":
        return outcome
    mode = np.asarray(failure_mode, dtype=object)
    final = np.asarray(final_outcome, dtype=object)
    nominal = np.asarray(nominal, dtype=bool)
    out = outcome.copy()
    run_on = np.isin(mode, RUN_ON_MODES)
    out = np.where(run_on & ~nominal, final, out)
    out = np.where(run_on & nominal, "excluded", out)
    out = np.where(mode == "dropped_while_closing", "unstable", out)
    out = np.where(np.isin(mode, ALWAYS_EXCLUDED), "excluded", out)
    return out
