"""Pipeline stage: Hydra config schema and validation, one job, outputs (Parquet, JSON, rerun), sweeps."""
