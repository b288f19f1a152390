"""Shared FMI glue: variable declaration from the parameter tables, input checks,
refusals, FMU state.

Physics never imports this package (tests/test_import_graph.py reads every import); slaves do.
The parameter table type physics declares its tables with is ``fmu_src.params_table``.
"""
