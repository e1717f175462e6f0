"""What the stages share, by what it does: settings.py (params.yaml), reading.py (the artifacts
a stage takes in), running.py (the run pool, progress, provenance, errors). A stage imports
these and the library, never another stage (import-linter's contract in pyproject.toml)."""
