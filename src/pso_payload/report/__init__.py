"""Report stage: read the jobs' files (inputs), tables and statistics, Figures 3-6, README text (build)."""
