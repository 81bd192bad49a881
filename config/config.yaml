# Workflow configuration. The training grid (explorations, syncs, seeds, hyperparameters)
# joins this file with the workflow issue.
cases_file: config/cases.yaml
cases: [case1, case2, case3, case4, case5, v1, v2, v3]
