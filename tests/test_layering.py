"""Imports go one way: host -> firmware_model -> dsp (docs/design.md, "Layout and imports").

Every module's imports are parsed with ast (not grepped), so `import x as y`, `from x import y`
and imports inside functions are all seen.
"""

import ast
import subprocess
import sys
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


# Start-up: building the whole parser (every `rotorfdi CMD --help` and argument error) must not
# load what only running a command needs (docs/performance.md "Start-up").
HEAVY = ("numba", "scipy", "matplotlib", "firmware_model.compiled_isr", "dsp.c3x")


def test_building_the_parser_loads_no_heavy_module():
    probe = ("import sys\nimport host.cli\nhost.cli.build_parser()\n"
             f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "", f"loaded while building the parser: {r.stdout.strip()}"


def test_the_heavy_modules_are_seen_when_they_are_loaded():
    """The guard's probe sees a heavy import: a command's run path does load them."""
    probe = ("import sys\nimport host.cmd_run, firmware_model.target\n"
             f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "firmware_model.compiled_isr" in r.stdout.strip().split(",")
