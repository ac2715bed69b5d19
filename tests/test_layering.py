"""The house's rules, read from every module's imports (parsed with ast, not grepped, so
`import x as y`, `from x import y` and imports inside functions are all seen):

- packages import one way: host -> firmware_model -> dsp (docs/design.md, "Layout and imports");
- inside dsp, the number formats (dsp.formats) import neither the trace compiler nor a kernel; a
  kernel (a module at dsp/ top level) imports dsp.formats and other kernels, never dsp.trace:
  the compiler sits above the kernels it traces;
- nothing in the library (dsp, firmware_model, host outside host.cli) imports the command line;
- no module imports another module's private name;
- no import circle.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dsp", "firmware_model", "host", "benchmarks")
FORBIDDEN = {"dsp": {"firmware_model", "host"}, "firmware_model": {"host"}}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(path: Path, modules=MODULES) -> list[tuple[str, str]]:
    """(imported module, imported name or '') of every import of ours in ``path``: ``from
    pkg import mod`` names the module pkg.mod; ``from mod import name`` the module and the name."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, "") for a in node.names if a.name.split(".")[0] in PACKAGES]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] in PACKAGES:
            for a in node.names:
                full = f"{node.module}.{a.name}"
                found.append((full, "") if full in modules else (node.module, a.name))
    return found


def _imported_packages(path: Path) -> set[str]:
    return {m.split(".")[0] for m, _ in _imports(path)}


def _offenders(rule, modules=MODULES) -> dict[str, list[str]]:
    """{module: [imports breaking ``rule(importer, imported module, name)``]}."""
    out = {}
    for name, path in modules.items():
        bad = sorted({f"{m}.{n}" if n else m for m, n in _imports(path, modules)
                      if rule(name, m, n)})
        if bad:
            out[name] = bad
    return out


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _is_kernel(module: str) -> bool:
    """A dsp kernel: a module at dsp/ top level."""
    return module.count(".") == 1 and module.startswith("dsp.")


def _upward(me, m, n) -> bool:
    return any(_inside(me, p) and m.split(".")[0] in up for p, up in FORBIDDEN.items())


def _format_imports_above(me, m, n) -> bool:
    return _inside(me, "dsp.formats") and _inside(m, "dsp") and not _inside(m, "dsp.formats")


def _kernel_imports_trace(me, m, n) -> bool:
    return _is_kernel(me) and _inside(m, "dsp") and not (_inside(m, "dsp.formats")
                                                         or _is_kernel(m))


def _library_imports_cli(me, m, n) -> bool:
    """benchmarks may: they time the command line (start-up, fleet) as a user runs it."""
    return any(_inside(me, p) for p in ("dsp", "firmware_model", "host")) \
        and not _inside(me, "host.cli") and _inside(m, "host.cli")


def _private_name(me, m, n) -> bool:
    return n.startswith("_")


RULES = (_upward, _format_imports_above, _kernel_imports_trace, _library_imports_cli,
         _private_name)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_layering_package_imports_only_downward(package):
    assert any(_inside(m, package) for m in MODULES), f"{package}/ has no modules"
    assert not {me: v for me, v in _offenders(_upward).items() if _inside(me, package)}


def test_the_number_formats_import_no_kernel_and_no_trace():
    assert not _offenders(_format_imports_above)


def test_a_kernel_imports_formats_and_kernels_never_the_trace_compiler():
    assert [m for m in MODULES if _is_kernel(m)], "no kernels found"
    assert not _offenders(_kernel_imports_trace)


def test_the_library_never_imports_the_command_line():
    assert not _offenders(_library_imports_cli)


def test_no_module_imports_another_modules_private_name():
    assert not _offenders(_private_name)


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while not comp or comp[-1] != v:
                comp.append(stack.pop())
                on.discard(comp[-1])
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _graph(modules) -> dict[str, set[str]]:
    """Module -> the modules it imports (a submodule's implicit import of its package's
    ``__init__`` is not an edge: every submodule would close a circle with a lazy face)."""
    return {me: {m for m, _ in _imports(p, modules)} & set(modules) for me, p in modules.items()}


def test_no_import_circle():
    assert _circles(_graph(MODULES)) == []


def test_the_rules_see_what_they_forbid(tmp_path):
    """Planted: a format importing a kernel, a kernel importing the tracer, the library
    importing the CLI, a private name, a circle -- each rule reports it."""
    (tmp_path / "dsp" / "formats").mkdir(parents=True)
    (tmp_path / "dsp" / "trace").mkdir()
    (tmp_path / "host" / "cli").mkdir(parents=True)
    (tmp_path / "firmware_model").mkdir()
    files = {"dsp/formats/x.py": "from dsp.svf import run\n",
             "dsp/svf.py": "def f():\n    from dsp.trace import tracer\n",
             "dsp/trace/tracer.py": "import dsp.svf\n",
             "host/a.py": "from host.cli.cmd_run import Log\nfrom dsp.svf import _private\n",
             "host/cli/cmd_run.py": "import host.a\n",
             "firmware_model/x.py": "import host.a\n"}
    for rel, text in files.items():
        (tmp_path / rel).write_text(text)
    modules = {rel[:-3].replace("/", "."): tmp_path / rel for rel in files}
    for rule, module in zip(RULES, ("firmware_model.x", "dsp.formats.x", "dsp.svf", "host.a",
                                    "host.a")):
        assert module in _offenders(rule, modules), rule.__name__
    assert sorted(map(sorted, _circles(_graph(modules)))) == [
        ["dsp.svf", "dsp.trace.tracer"], ["host.a", "host.cli.cmd_run"]]


def test_layering_parser_sees_every_import_form(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("import host.cli as c\nfrom firmware_model import x\n"
                     "def f():\n    import dsp\n")
    assert _imported_packages(probe) == {"host", "firmware_model", "dsp"}


# Start-up: building the whole parser (every `rotorfdi CMD --help` and argument error) must not
# load what only running a command needs (docs/performance.md "Start-up").
HEAVY = ("numba", "scipy", "matplotlib", "firmware_model.compiled_isr", "dsp.formats.c3x")


def test_building_the_parser_loads_no_heavy_module():
    probe = ("import sys\nimport host.cli\nhost.cli.build_parser()\n"
             f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "", f"loaded while building the parser: {r.stdout.strip()}"


def test_the_heavy_modules_are_seen_when_they_are_loaded():
    """The guard's probe sees a heavy import: a command's run path does load them."""
    probe = ("import sys\nimport host.cli.cmd_run, firmware_model.target\n"
             f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "firmware_model.compiled_isr" in r.stdout.strip().split(",")
