"""Model selection with scikit-learn, apart from MLflow (``docs/models.md``).

- :mod:`.models`: label schemes, classifiers, grid search, evaluation (:func:`~.models.run_experiment`,
  :class:`~.models.ExperimentSpec`, :func:`~.models.study_specs`);
- :mod:`.splits`: grouped and random splits and CV folds.

Logging a result to MLflow is :mod:`graspqm.tracking`'s; the stage that does both is
:func:`graspqm.stages.models.select_and_log`. Nothing is imported here: import the module you need.
"""
