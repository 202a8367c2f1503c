"""docs/ stays true to the code: every generated table equals what the code gives today, and
every relative link in README.md and docs/*.md points to an existing file and heading."""

from __future__ import annotations

import importlib.util
import re
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
REGEN = "regenerate with: python docs/generate.py"


def _generator():
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "generate.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


GEN = _generator()


@pytest.fixture(scope="module")
def expected() -> dict[str, str]:
    return GEN.generated()


def _blocks() -> dict[str, list[tuple[str, str]]]:
    found: dict[str, list[tuple[str, str]]] = {}
    for page in PAGES:
        for name, body in GEN.blocks(page.read_text(encoding="utf-8")):
            found.setdefault(name, []).append((page.name, body))
    return found


def test_the_required_tables_are_generated():
    found = _blocks()
    assert any(p == "parameters.md" for p, _ in found.get("params", [])), "docs/parameters.md: no params block"
    assert any(p == "safety.md" for p, _ in found.get("failsafes", [])), "docs/safety.md: no failsafes block"
    assert any(p == "scenarios.md" for p, _ in found.get("scenario-keys", [])), "no scenario-keys block"
    assert any(p == "cli.md" for p, _ in found.get("cli", [])), "docs/cli.md: no cli block"


def test_every_generated_block_is_current(expected):
    for name, places in _blocks().items():
        assert name in expected, f"unknown generated block {name!r}"
        for page, body in places:
            assert body == expected[name], f"docs/{page}: block {name!r} is stale; {REGEN}"


def test_parameter_table_lists_every_registry_parameter(expected):
    names = re.findall(r"^\| `(\w+)` \|", expected["params"], re.M)
    assert "CTL_TYPE" in names and "NAV_DLL_ACT" in names and len(names) > 100


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`", "", heading.strip()).lower()
    text = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    out: set[str] = set()
    seen: dict[str, int] = {}
    in_code = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            in_code = not in_code
        m = re.match(r"^(#{1,6})\s+(.*)$", line)
        if m and not in_code:
            a = _anchor(m.group(2))
            n = seen.get(a, 0)
            seen[a] = n + 1
            out.add(a if n == 0 else f"{a}-{n}")
    return out


LINK_RE = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


@pytest.mark.parametrize("page", [ROOT / "README.md", *PAGES], ids=lambda p: p.name)
def test_relative_links_resolve(page: Path):
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    for target in LINK_RE.findall(text):
        if re.match(r"^[a-z]+:", target):
            continue  # http:, https:, mailto:
        file, _, frag = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        assert dest.exists(), f"{page.name}: link {target!r}: no file {dest}"
        if frag and dest.suffix == ".md":
            assert frag in _anchors(dest), f"{page.name}: link {target!r}: no heading #{frag}"


def test_scenarios_md_lists_every_shipped_scenario_where_it_is():
    from sitl_tools.scenario import shipped_scenarios

    text = (DOCS / "scenarios.md").read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| `([a-z0-9_]+)` \|", text, re.M))
    assert set(shipped_scenarios()) <= rows, set(shipped_scenarios()) - rows
    assert "sitl_tools/data/scenarios" in text and "gcs_tools/data/scenarios" not in text
