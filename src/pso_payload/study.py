"""``python -m pso_payload.study NAME [--set KEY=VALUE ...]``: run a study of conf/study/ (see pipeline/study/)."""

from .pipeline.study.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
