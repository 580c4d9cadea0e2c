"""The reports' prose: Jinja2 templates in a ``templates/`` folder next to the study code that fills them.

Whitespace control: a block tag's own line is removed (``trim_blocks``, ``lstrip_blocks``) and the file's last
newline is kept, so a template reads like the Markdown it writes; undefined names are errors."""

from functools import cache
from pathlib import Path

import jinja2


@cache
def environment(folder: str) -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(folder), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)


def render(module_file: str, name: str, **context) -> str:
    """Render ``templates/<name>`` of the study whose module is ``module_file`` (pass ``__file__``)."""
    folder = str(Path(module_file).resolve().parent / "templates")
    return environment(folder).get_template(name).render(**context)
