"""Imports go one way: host -> firmware_model -> dsp (docs/design.md, "Layout and imports").

Every module's imports are parsed with ast (not grepped), so `import x as y`, `from x import y`
and imports inside functions are all seen.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"dsp": {"firmware_model", "host"}, "firmware_model": {"host"}}


def _imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_layering_package_imports_only_downward(package):
    modules = _modules(package)
    assert modules, f"{package}/ has no modules"
    offenders = {
        str(p.relative_to(ROOT)): sorted(_imported_packages(p) & FORBIDDEN[package]) for p in modules
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, f"upward imports: {offenders}"


def test_layering_parser_sees_every_import_form(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("import host.cli as c\nfrom firmware_model import x\ndef f():\n    import dsp\n")
    assert _imported_packages(probe) == {"host", "firmware_model", "dsp"}
