"""The tree shows the architecture: tfcosim's subpackages import only downward
in the documented order, every module docs/architecture.md names exists, and
every subpackage is named there and says what it holds."""
import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "tfcosim"
DOC = (REPO / "docs" / "architecture.md").read_text()
#: the layers of tfcosim/, lowest first (docs/architecture.md, "Modules")
ORDER = ("util", "ssp", "cosim", "build", "engines", "plots", "mission", "studies", "commands")


def _subpackage(path: Path) -> str:
    rel = path.relative_to(PKG).parts
    return rel[0] if len(rel) > 1 else "(top)"


def _imports(path: Path):
    """Every tfcosim module ``path`` imports (function-level imports included)."""
    rel = path.relative_to(REPO).with_suffix("").parts
    pkg = list(rel[:-1]) if rel[-1] != "__init__" else list(rel[:-1])
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [mod] if node.module else [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "tfcosim" and len(parts) > 1:
                yield parts[1]


def test_the_order_is_the_documented_one():
    assert " → ".join(f"`{p}`" for p in ORDER) in DOC


def test_subpackages_import_only_downward():
    wrong = []
    for path in sorted(PKG.rglob("*.py")):
        src = _subpackage(path)
        for dst in _imports(path):
            if dst == src or not (PKG / dst).is_dir() or src == "(top)":
                continue
            if src not in ORDER or ORDER.index(dst) > ORDER.index(src):
                wrong.append(f"{path.relative_to(REPO)} imports tfcosim.{dst}")
    assert not wrong, wrong


def test_every_subpackage_is_documented_and_says_what_it_holds():
    subs = sorted(p.name for p in PKG.iterdir() if (p / "__init__.py").is_file())
    assert set(subs) == set(ORDER), subs
    for name in subs:
        assert f"tfcosim/{name}/" in DOC, name
        doc = ast.get_docstring(ast.parse((PKG / name / "__init__.py").read_text()))
        assert doc and len(doc.split()) >= 12, f"tfcosim/{name}/__init__.py has no paragraph"
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert len(top) <= 6, top
    comps = sorted(p.name for p in (REPO / "components").iterdir() if (p / "__init__.py").is_file())
    assert comps == ["controller", "extractor", "seabed", "sounders", "vehicle"]
    for name in comps:
        assert f"`{name}/`" in DOC, name


def _named_modules():
    """(package folder, module file) pairs named in the Modules section."""
    section = DOC[DOC.index("## Modules"): DOC.index("**Compiled physics.**")]
    out = []
    for block in re.split(r"\n\*\*", section):
        m = re.match(r"`(tfcosim/[a-z_]+/)`", block)
        if m:
            for f in re.findall(r"`([a-z_0-9]+\.py)`", block):
                out.append((m.group(1), f))
    phys = section[section.index("**Physics**"):]
    for row in re.findall(r"^\| `([a-z]+/)` \| (.*)$", phys, flags=re.M):
        for f in re.findall(r"`([a-z_0-9]+\.py)`", row[1]):
            out.append(("components/" + row[0], f))
    return out


@pytest.mark.parametrize("folder,module", _named_modules())
def test_every_module_the_architecture_names_exists(folder, module):
    assert (REPO / folder / module).is_file(), f"{folder}{module}"


def test_the_architecture_names_every_module():
    named = {(f, m) for f, m in _named_modules()}
    missing = []
    for sub in ORDER:
        for p in (PKG / sub).glob("*.py"):
            if p.name not in ("__init__.py", "__main__.py") and (f"tfcosim/{sub}/", p.name) not in named:
                missing.append(f"tfcosim/{sub}/{p.name}")
    for pkg in ("controller", "extractor", "seabed", "sounders", "vehicle"):
        for p in (REPO / "components" / pkg).glob("*.py"):
            if p.name != "__init__.py" and (f"components/{pkg}/", p.name) not in named:
                missing.append(f"components/{pkg}/{p.name}")
    assert not missing, missing
