"""The kinematic grasp planner: candidate grasps planned on a fixed object (``docs/candidates.md``).

- :mod:`.candidates`: the planner (:func:`~.candidates.sample_candidates`, :class:`~.candidates.CandidateSampler`):
  sampling, contacts, rejections, the candidates table;
- :mod:`.sampler_params`: its settings (:class:`~.sampler_params.SamplerParams`);
- :mod:`.families`: the grasp families' draws (what an attempt starts from);
- :mod:`.approach`: the approach along the draw's direction;
- :mod:`.closing`: the kinematic closing strategies (links touching a fixed object);
- :mod:`.closing_rule`: one closing rule per hand, shared with the physics controller
  (:mod:`graspqm.simulation.controller`) and read by :mod:`graspqm.hands`;
- :mod:`.feasibility`: the table clearance.

Nothing is imported here: import the module you need (``graspqm.planning.candidates``).
"""
