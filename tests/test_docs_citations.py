# SPDX-License-Identifier: GPL-3.0-or-later
"""Every Markdown document a tracked file cites exists in the repository, and so does every cited
section of ``docs/``.

Two citation forms are checked, in every tracked text file:

* A Markdown file name such as ``docs/afc_ral.md``, ``firmware/LINK_FRAMES.md`` or ``CONTRACT.md``
  must be a tracked file: a path from the root or from the citing file's folder, or a bare name
  found anywhere in the tree. A path right after ``owner/repo:`` names another project's file and
  is not checked; neither are the reports the bench writes (``GENERATED``).
* ``docs/<name>.md §N`` and its lists (``§2.1, §3 and §6.1``, ``§1-§3``, ``§4 steps 2, 3 and 8``,
  ``§7 bug 5``): every section number must be a ``##``/``###`` heading of that document.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path, PurePosixPath

ROOT = Path(__file__).resolve().parents[1]

GENERATED = frozenset({"rates.md", "cpu_load.md", "report.md"})
"""Written into out/ by ``make profile`` and the report builder, never tracked."""

DOCUMENT = re.compile(r"(?<![\w./:-])([\w./-]*\w\.md)\b")
SECTIONS = re.compile(
    r"(?<![\w./:-])(docs/[\w/]+\.md)"
    r"((?:(?:,\s*|\s+and\s+|\s*-\s*|\s+)§\d+(?:\.\d+)*"
    r"(?:\s+(?:steps?|bugs?)\s+\d+(?:(?:,\s*|\s+and\s+)\d+)*)?)+)"
)
SECTION_NUMBER = re.compile(r"§(\d+(?:\.\d+)*)")
HEADING = re.compile(r"^#{2,3}\s+(\d+(?:\.\d+)*)\.?\s", re.MULTILINE)


def _tracked() -> list[str]:
    listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True)
    return [name for name in listing.stdout.decode().split("\0") if name]


def _text(name: str) -> str | None:
    if name.endswith(".mcap"):
        return None
    data = (ROOT / name).read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _exists(cited: str, citing: str, tracked: frozenset[str], basenames: frozenset[str]) -> bool:
    if PurePosixPath(cited).name in GENERATED:
        return True
    if "/" not in cited:
        return cited in basenames
    relative = PurePosixPath(citing).parent / cited
    return cited in tracked or str(relative) in tracked


def _sections(document: str) -> frozenset[str]:
    return frozenset(HEADING.findall((ROOT / document).read_text(encoding="utf-8")))


def problems_in(citing: str, text: str, tracked: frozenset[str]) -> list[str]:
    """Every citation of ``text`` (the content of ``citing``) that points nowhere."""
    basenames = frozenset(PurePosixPath(name).name for name in tracked)
    found = []
    for number, line in enumerate(text.splitlines(), start=1):
        found += [
            f"{citing}:{number}: {cited} is not in the repository"
            for cited in DOCUMENT.findall(line)
            if not _exists(cited, citing, tracked, basenames)
        ]
        for document, tail in SECTIONS.findall(line):
            if document not in tracked:
                continue
            headings = _sections(document)
            found += [
                f"{citing}:{number}: {document} has no section {section}"
                for section in SECTION_NUMBER.findall(tail)
                if section not in headings
            ]
    return found


def test_every_cited_document_and_section_exists() -> None:
    names = _tracked()
    tracked = frozenset(names)
    found = []
    for name in names:
        text = _text(name)
        if text is not None:
            found += problems_in(name, text, tracked)
    assert not found, "\n".join(found)


def test_the_checker_reports_a_missing_document_and_a_missing_section() -> None:
    tracked = frozenset(_tracked())
    gone = "gone_notes" + ".md"  # split, so that this file itself cites nothing missing
    text = (
        f"see docs/afc_ral.md §6, §7 bugs 2 and 8, docs/afc_ral.md §1-§{99} and {gone} §4;\n"
        "fine: docs/lps_tdoa3.md §4 steps 2, 3 and 8, §4.4, CONTRACT.md, out/profile/rates.md,\n"
        "bitcraze/lps-node-firmware:docs/protocols/tdoa3_protocol.md\n"
    )
    assert problems_in("hil/example.py", text, tracked) == [
        f"hil/example.py:1: {gone} is not in the repository",
        "hil/example.py:1: docs/afc_ral.md has no section 99",
    ]
