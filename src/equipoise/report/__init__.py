"""What a person reads: plots, animations, self-contained HTML reports and run folders.

Submodules are imported on demand (matplotlib is heavy): :mod:`.plots`, :mod:`.animation`,
:mod:`.html` (the report builder), :mod:`.folder` (a report over a folder's files),
:mod:`.rundir` (``write_run``/``load_run``), :mod:`.cosim_plots`.
"""
