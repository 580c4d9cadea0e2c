"""Entry point of the Hydra pipeline: ``python -m pso_payload.run [overrides] [-m]``.

One job by default (the paper experiment: classic PSO, paper layout, seed 0, 50 x 100);
``-m variant=classic,tviw,sapso seed=0,1,2 layout=paper,dense`` sweeps the product, and
``experiment=paper`` runs the paper's sweep from config. Launchers: ``hydra/launcher=joblib``
(local processes), ``ray`` / ``ray_local`` (extra ``[ray]``), ``slurm`` / ``submitit_local``
(extra ``[slurm]``). Keys are checked against the schema before Hydra starts. See docs/pipeline.md.
"""

from __future__ import annotations

import sys

import hydra

from .config import CONF_DIR, ConfigError, check_overrides
from .job import task

hydra_main = hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")(task)


def main() -> None:
    try:
        check_overrides(sys.argv[1:])
    except ConfigError as exc:
        print(f"pso_payload.run: config error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    hydra_main()


if __name__ == "__main__":
    main()
