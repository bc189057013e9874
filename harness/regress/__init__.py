"""The regression check of a sweep's results against a baseline (results/baselines/ci.parquet,
rewritten only deliberately, by `make baseline`):

One module per job: `check` (the inputs compared, then everything else; the report of
it), `exact` (the deterministic figures), `speed` (the relative speeds' bootstrap test and
a drop's re-measurement), `remeasure` (the core measuring two runs again, interleaved),
`rebuild` (the run that made a results row), `rows` (which rows are one run, and their
names) and `regression` (what a check found).
"""
