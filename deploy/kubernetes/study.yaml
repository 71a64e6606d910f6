# The study the coordinator serves (docs/farm-api.md, "Study file"); the same as deploy/study.toml.
apiVersion: v1
kind: ConfigMap
metadata:
  name: pulsefarm-study
  labels:
    app.kubernetes.io/name: pulsefarm
data:
  study.toml: |
    name = "demo"
    seed = 2019
    train_subjects = 20
    test_subjects = 5
    beats = 11
    train_discretization = "fast-train"
    test_discretization = "fast-test"
    max_attempts = 3
