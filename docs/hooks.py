"""MkDocs hook: the scenario reference page's field tables, generated from the schema at build time
(planner.scenario.reference), so every field, unit and default is the loader's own."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

MARKER = "<!-- scenario-reference -->"


def on_page_markdown(markdown, page, config, files):
    if MARKER not in markdown:
        return markdown
    from planner.scenario.reference import reference_markdown

    return markdown.replace(MARKER, reference_markdown())
