"""The entry point of every ``scmgc`` command, one module each: what the CLI (:mod:`scmgc.cli`,
option parsing and printing only) calls once it has parsed the options. An entry point loads its
spec once (:class:`scmgc.models.LoadedSpec`) and hands that to every stage it runs.

========================  ===================================================================
command                   entry point
========================  ===================================================================
``compile``               :func:`scmgc.commands.compile.run_compile`
``check``                 :func:`scmgc.commands.check.run_check`
``refine``                :func:`scmgc.commands.refine.run_refine`
``shield``                :func:`scmgc.commands.shield.run_shield`
``convert``               :func:`scmgc.commands.convert.convert_spec`
``pipeline``              :func:`scmgc.commands.main_job.run_main_job`
``simulate``              :func:`scmgc.commands.simulate.run_simulate`
``sweep``                 :func:`scmgc.commands.sweep.run_sweep`
``report``                :func:`scmgc.commands.report.run_report`
``train``                 :func:`scmgc.commands.train.run_train`
``verify-policy``         :func:`scmgc.commands.train.verify_run`
``fmt``, ``lsp``,         one call each into their own module: :func:`scmgc.syntax.format_files.format_paths`,
``schema``                :func:`scmgc.lsp.server.serve`, :func:`scmgc.syntax.yaml_schema.schema_text`
========================  ===================================================================
"""
