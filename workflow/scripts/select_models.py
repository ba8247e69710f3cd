"""One model-selection job: every experiment of a dataset x label scheme x feature set, logged to MLflow."""

from graspqm.logs import setup_logging
from graspqm.stages.models import run_select_models

log = setup_logging(snakemake.log[0])  # noqa: F821 (snakemake injects the object)
p = snakemake.params  # noqa: F821
run_select_models(
    snakemake.input.dataset,  # noqa: F821
    p.specs,
    snakemake.output[0],  # noqa: F821
    tracking_uri=p.uri,
    experiment=p.experiment,
    study=p.experiment,
    hands=p.hands,
    objects=p.objects,
    config_digest=p.config_digest,
    seed=p.seed,
    cv_folds=p.cv_folds,
    test_size=p.test_size,
    log=log,
)
