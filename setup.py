"""Build hook (the project metadata is in pyproject.toml): a package built from a git checkout records
that checkout's commit in ``pso_payload/BUILD_COMMIT``, so jobs run from a non-editable install
(``pip install .``) still say which code produced them (``pipeline/provenance.py``)."""

import importlib.util
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _provenance():
    spec = importlib.util.spec_from_file_location("_pso_payload_provenance",
                                                  HERE / "src" / "pso_payload" / "pipeline" / "provenance.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildPyWithCommit(build_py):
    def run(self):
        super().run()
        prov = _provenance()
        commit = prov.checkout_commit(HERE)
        target = Path(self.build_lib) / "pso_payload" / prov.BUILD_COMMIT
        if commit and target.parent.is_dir():
            target.write_text(commit + "\n")


setup(cmdclass={"build_py": BuildPyWithCommit})
