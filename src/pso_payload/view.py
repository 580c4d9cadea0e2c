"""``python -m pso_payload.view DIR ... [--web-port N] [--grpc-port N]``: recordings in a browser (see pipeline/view.py)."""

from .pipeline.view import main

if __name__ == "__main__":
    raise SystemExit(main())
