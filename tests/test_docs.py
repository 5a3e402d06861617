"""The documentation: the site builds strictly, every page is in the nav, the README is short.

- ``mkdocs build --strict`` (MkDocs, Material, mkdocstrings on a few modules) into a
  temporary folder succeeds with no warning: MkDocs then has checked every link and
  anchor between pages, and mkdocstrings every docstring it renders.
- Every Markdown file under ``docs/`` appears in ``mkdocs.yml``'s nav, and every nav entry
  is a file under ``docs/``.
- ``README.md`` is at most 15 KB and each of its relative links names an existing file.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
README_LIMIT = 15_000  # bytes (issue 28: "at most 15 KB")
#: A Markdown link or image, [text](target) or ![alt](target), with an optional title.
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def nav_pages(entries) -> list[str]:
    """The page paths of a MkDocs nav (nested lists of strings and one-key mappings)."""
    found = []
    for entry in entries:
        value = next(iter(entry.values())) if isinstance(entry, dict) else entry
        if isinstance(value, list):
            found += nav_pages(value)
        elif not re.match(r"[a-z]+://", value):
            found.append(value)
    return found


def load_config() -> dict:
    """mkdocs.yml, ignoring the ``!!python/name:`` style tags some plugins use."""
    class Loader(yaml.SafeLoader):
        pass

    Loader.add_multi_constructor("", lambda loader, suffix, node: None)
    return yaml.load((REPO / "mkdocs.yml").read_text(encoding="utf-8"), Loader=Loader)


def test_site_builds_strictly_without_warnings(tmp_path):
    env = os.environ | {"NO_MKDOCS_2_WARNING": "1", "PYTHONPATH": str(REPO)}
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--clean",
         "--site-dir", str(tmp_path / "site")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    log = result.stdout + result.stderr
    warnings = [line for line in log.splitlines() if re.match(r"\s*(WARNING|ERROR)\b", line)]
    assert result.returncode == 0 and warnings == [], log
    assert (tmp_path / "site" / "index.html").is_file()
    assert (tmp_path / "site" / "api" / "robot" / "index.html").is_file()


def test_every_docs_page_is_in_the_nav():
    nav = nav_pages(load_config()["nav"])
    pages = sorted(p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md"))
    assert sorted(set(pages) - set(nav)) == [], "pages missing from mkdocs.yml's nav"
    assert sorted(set(nav) - set(pages)) == [], "nav entries with no file under docs/"
    assert len(nav) == len(set(nav)), "a page appears twice in the nav"


def test_readme_is_short():
    size = (REPO / "README.md").stat().st_size
    assert size <= README_LIMIT, f"README.md is {size} bytes; move detail into docs/"


def test_readme_relative_links_exist():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    targets = [t for t in LINK.findall(text) if not re.match(r"[a-z]+:|#", t)]
    assert targets, "the README links into docs/"
    missing = [t for t in targets if not (REPO / t.split("#")[0]).exists()]
    assert missing == [], f"README.md links to missing files: {missing}"
