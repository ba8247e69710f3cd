"""The workflow's stage entry points: one module per ``workflow/rules/*.smk``.

A stage reads the files its rule declares, calls the pure domain functions of
:mod:`graspqm` and writes its outputs atomically (:mod:`graspqm.io`); the domain
modules do no stage file I/O of their own. ``workflow/scripts/<rule>.py`` calls
``graspqm.stages.<rules file>.run_<rule>``.
"""
