"""Model selection with scikit-learn, apart from MLflow (``docs/models.md``).

- :mod:`.experiments`: label schemes, classifiers, the experiments (:class:`~.experiments.ExperimentSpec`,
  :func:`~.experiments.study_specs`); no scikit-learn, so the workflow's parse does not import it;
- :mod:`.models`: pipelines, grid search, evaluation (:func:`~.models.run_experiment`);
- :mod:`.splits`: grouped and random splits and CV folds.

Logging a result to MLflow is :mod:`graspqm.tracking`'s; the stage that does both is
:func:`graspqm.stages.models.select_and_log`. Nothing is imported here: import the module you need.
"""
