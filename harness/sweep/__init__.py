"""A sweep: the runs of a config that are not done yet, run through an executor, every
outcome stored as it arrives. One module per job: `run` (the entry: checks, executor,
then a product or a study, then the pictures), `batch` (lists of runs into one store,
skipping those done before), `staged` (the stages of a study, each choosing once the
stages it uses have), `devices` (a study once per device) and `pictures` (Figure 4's
renders)."""
