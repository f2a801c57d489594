"""The README and the pages of docs/, and the code blocks in them, for the tests that run their examples.

A Python block right after a line that is exactly `MARKER` runs in-process as written (`test_examples`); the
HTTP, zenoh and robot-side examples are found by where they are (a page, a section, the paragraph they follow)
and run against real servers (`test_http_examples`, `test_zenoh_examples`).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = (README, *sorted(DOCS.glob("*.md")))
MARKER = "<!-- README examples marked like this run in the test suite -->"


def name(page: Path) -> str:
    """The page's path in the repository, e.g. `docs/http.md`."""
    return page.relative_to(ROOT).as_posix()


def blocks(text: str, language: str) -> list[str]:
    """The code blocks of `language` in a markdown text, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```$", text, flags=re.S | re.M)


def marked(text: str) -> list[str]:
    """The Python blocks right after a line that is exactly MARKER."""
    return re.findall(rf"^{re.escape(MARKER)}\n```python\n(.*?)^```$", text, flags=re.S | re.M)


def section(text: str, heading: str) -> str:
    """The text of the section `## heading`, up to the next heading of that level or above."""
    parts = re.split(rf"^## {re.escape(heading)}\n", text, maxsplit=1, flags=re.M)
    assert len(parts) == 2, f"no section '## {heading}'"
    return re.split(r"^#{1,2} ", parts[1], maxsplit=1, flags=re.M)[0]


def block_after(text: str, lead: str, language: str) -> str:
    """The first `language` block after the paragraph that starts with `lead` (e.g. `**HTTP**`)."""
    parts = re.split(rf"^{re.escape(lead)}", text, maxsplit=1, flags=re.M)
    assert len(parts) == 2, f"no paragraph starting with {lead}"
    return blocks(parts[1], language)[0]


def commands(block: str) -> list[str]:
    """The commands of a shell block: continuation lines joined, comments and blank lines dropped."""
    lines = block.replace("\\\n", " ").splitlines()
    return [line for line in (re.sub(r"\s+#.*$", "", line).strip() for line in lines) if line]
