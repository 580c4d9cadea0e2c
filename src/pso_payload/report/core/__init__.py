"""Report framework shared by every study: the job finder (jobs, settings), style, tables, statistics, the best
known J, figures, templates and atomic output."""
