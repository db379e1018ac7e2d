"""The specification lives in the repository (docs/specification.md), and what cites it can find it.

* README.md, docs/ and spacerl/ must not point to a file outside the repository: no
  ``../shared``, no ``SPEC.md`` and no bare "SPEC §N" (the old specification, which a clone lacks).
* Every "docs/specification.md §N" (or §N.M, or a range §N–§M / §N–M) names a section that the
  document has: a heading "## N. …" or "### N.M …".
* The Table 1 of docs/specification.md §5.1 agrees with ``spacerl.config.TABLE1``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPEC_DOC = ROOT / "docs" / "specification.md"
TEXT_SUFFIXES = {".py", ".md", ".txt", ".json", ".toml", ".cfg", ".sh", ".rst", ".yml", ".yaml"}

#: what a reference to the old, out-of-repository specification looks like
FORBIDDEN = [
    (re.compile(r"\.\./shared"), "../shared"),
    (re.compile(r"shared/SPEC"), "shared/SPEC"),
    (re.compile(r"SPEC\.md"), "SPEC.md"),
    (re.compile(r"\bSPEC\b"), "SPEC (the old specification; cite docs/specification.md §N)"),
]
SECTION = r"\d+(?:\.\d+)?"
REFERENCE = re.compile(rf"docs/specification\.md\s+§({SECTION})(?:\s*[–-]\s*§?({SECTION}))?")


def _scanned_files() -> list[Path]:
    files = [ROOT / "README.md"]
    for folder in ("docs", "spacerl"):
        files += sorted(p for p in (ROOT / folder).rglob("*")
                        if p.is_file() and p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts)
    return files


def _sections() -> set[str]:
    found = set()
    for line in SPEC_DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^(##|###) (\d+(?:\.\d+)?)\.? ", line)
        if m:
            found.add(m.group(2))
    return found


def test_the_specification_is_in_the_repository():
    assert SPEC_DOC.is_file()
    assert {str(n) for n in range(1, 8)} <= _sections(), "docs/specification.md must have sections 1 to 7"
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/specification.md" in readme, "README.md must point to the specification"


def test_no_reference_to_a_specification_outside_the_repository():
    bad = []
    for path in _scanned_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            for pattern, what in FORBIDDEN:
                if pattern.search(line):
                    bad.append(f"{path.relative_to(ROOT)}:{lineno}: {what}: {line.strip()[:100]}")
    assert not bad, "references to the out-of-repository specification:\n" + "\n".join(bad)


def test_every_section_reference_exists():
    sections = _sections()
    files = _scanned_files() + sorted((ROOT / "tests").glob("*.py")) + sorted((ROOT / "scripts").glob("*"))
    files += [ROOT / "results" / "RESULTS.md"]
    missing, count = [], 0
    for path in files:
        if not path.is_file() or path.suffix not in TEXT_SUFFIXES:
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            for m in REFERENCE.finditer(line):
                for number in filter(None, m.groups()):
                    count += 1
                    if number not in sections:
                        missing.append(f"{path.relative_to(ROOT)}:{lineno}: §{number}")
    assert count > 0, "expected the code and docs to cite docs/specification.md"
    assert not missing, f"sections cited but not in docs/specification.md ({sorted(sections)}):\n" + "\n".join(missing)


def test_reference_pattern():
    refs = [g for m in REFERENCE.finditer("docs/specification.md §2–3, docs/specification.md §5.4 \"Gather\"")
            for g in m.groups() if g]
    assert refs == ["2", "3", "5.4"]


# ----- Table 1 of §5.1 against spacerl.config.TABLE1 -------------------------------------------
COLUMNS = {"PC": "PointCircle", "PG": "PointGather", "AC": "AntCircle", "AG": "AntGather", "Gr": "Grid",
           "BN": "Bottleneck", "CR": "CarRacing"}


def _number(cell: str) -> float:
    cell = cell.strip().replace(",", "")
    if cell.startswith("log "):
        return math.log(float(cell[4:]))
    return float(cell)


def _ints(cell: str) -> tuple[int, ...]:
    return tuple(int(x) for x in re.findall(r"\d+", cell))


#: row label (its start) → how to read a cell → the TaskPreset fields it gives
ROWS = {
    "reward discount γ": (_number, ("gamma",)),
    "cost and divergence discounts": (_number, ("gamma_c", "gamma_d")),
    "trust-region size δ": (_number, ("delta",)),
    "GAE λ_R": (_number, ("lam_r",)),
    "GAE λ_C": (_number, ("lam_c",)),
    "GAE λ_D": (_number, ("lam_d",)),
    "batch size": (lambda c: int(_number(c)), ("batch_size",)),
    "rollout length": (lambda c: int(_number(c)), ("horizon",)),
    "constraint threshold h_C": (_number, ("h_c",)),
    "initial divergence threshold": (_number, ("hd0",)),
    "policy updates": (lambda c: int(_number(c)), ("updates",)),
    "policy hidden layers": (_ints, ("policy_hidden",)),
    "critics": (lambda c: "linear" if c.strip() == "linear" else "mlp", ("critic",)),
    "projection reported": (lambda c: {"KL": "kl", "2-norm": "l2"}[c.strip()], ("projection",)),
    "initial log std": (_number, ("init_log_std",)),
}


def _table1() -> tuple[list[str], dict[str, list[str]]]:
    text = SPEC_DOC.read_text(encoding="utf-8")
    section = text.split("### 5.1 ", 1)[1].split("\n### ", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = {}
    for ln in lines[2:]:
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        rows[cells[0]] = cells[1:]
        if len(rows) == len(ROWS):
            break
    return header[1:], rows


def test_table1_in_the_specification_matches_config():
    from spacerl.config import TABLE1

    header, rows = _table1()
    assert [COLUMNS[h] for h in header] == list(TABLE1)
    seen = set()
    for label, cells in rows.items():
        key = next((k for k in ROWS if label.startswith(k)), None)
        assert key is not None, f"unexpected row in docs/specification.md §5.1's Table 1: {label!r}"
        seen.add(key)
        read, fields = ROWS[key]
        for column, cell in zip(header, cells):
            preset = TABLE1[COLUMNS[column]]
            for name in fields:
                want = getattr(preset, name)
                got = read(cell)
                if isinstance(want, float):
                    assert got == pytest.approx(want), f"{label} / {column}: doc {cell!r}, TABLE1 {want!r}"
                else:
                    assert tuple(got) == tuple(want) if isinstance(want, tuple) else got == want, (
                        f"{label} / {column}: doc {cell!r}, TABLE1 {want!r}")
    assert seen == set(ROWS), f"rows missing from the table: {sorted(set(ROWS) - seen)}"
