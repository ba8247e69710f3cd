# graspqm: grasp success prediction with quality metrics.
# Thin by design: stages live in workflow/rules/, the domain in src/graspqm/.
import os

from snakemake.utils import min_version, validate

from graspqm.configcheck import check_config, config_path, validate_config

min_version("9.0")


# The paper's study is the default; a --configfile given on the command line replaces it
# (Snakemake would otherwise merge the two, mixing hands and objects of both).
if not workflow.overwrite_configfiles:

    configfile: os.path.join(workflow.basedir, "config/config.yaml")



# Checked before any job: a schema error or a dangling reference (an object, a weight variant, a sidecar,
# a hand that does not load) stops even `snakemake -n`, with one short message naming the file and key.
# (Jobs re-read this file; the main process has checked the config by then.)
CONFIG_FILE = ", ".join(map(str, workflow.overwrite_configfiles)) or os.path.join(workflow.basedir, "config/config.yaml")
if workflow.is_main_process:
    validate_config(config, os.path.join(workflow.basedir, "workflow/schemas/config.schema.yaml"), CONFIG_FILE)
validate(config, "workflow/schemas/config.schema.yaml")
if workflow.is_main_process:
    check_config(config, CONFIG_FILE, resolve=lambda p: config_path(p, workflow.basedir))


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/objects.smk"
include: "workflow/rules/hands.smk"
include: "workflow/rules/candidates.smk"
include: "workflow/rules/metrics.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/labels.smk"
include: "workflow/rules/models.smk"
include: "workflow/rules/report.smk"


rule all:
    input:
        all_targets(),
    default_target: True
