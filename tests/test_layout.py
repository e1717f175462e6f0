"""The package layout keeps the information barrier: import-linter's contracts (pyproject.toml,
run by `make lint`) hold on the code, break on a deliberate violation, and no module of the
library is in an import circle."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")

pytest.importorskip("importlinter")
grimp = pytest.importorskip("grimp")


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """import-linter on the packages under `root`, with the contracts of its pyproject.toml."""
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", "--config", str(root / "pyproject.toml")],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.fixture
def copy_of_the_code(tmp_path: Path) -> Path:
    for package in ("algae", "stages"):
        shutil.copytree(
            ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def test_the_contracts_hold_on_the_code():
    result = lint_imports(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "BROKEN" not in result.stdout


@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        # a learning step reading the hidden reward
        ("algae/irl.py", "import algae.user.oracle", "never imports the simulated user"),
        # through another module: the contract follows chains, not only direct imports
        ("algae/lm/queries.py", "import algae.user.evaluation", "never imports the simulated"),
        # a world that knows the learner
        ("algae/domains/grid.py", "import algae.planning", "hold worlds only"),
        # a stage that climbs into another stage
        ("stages/propose.py", "import stages.validate", "never another stage"),
    ],
)
def test_a_deliberate_violation_breaks_its_contract(copy_of_the_code, module, line, contract):
    path = copy_of_the_code / module
    path.write_text(path.read_text() + f"\n{line}  # a deliberate violation\n")
    result = lint_imports(copy_of_the_code)
    assert result.returncode != 0
    broken = result.stdout.split("Broken contracts", 1)[-1]
    assert contract in broken, result.stdout


def strongly_connected(graph, modules: set[str]) -> list[set[str]]:
    """The import graph's strongly connected components of more than one module (Tarjan's
    algorithm, iterative): each is an import circle."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles = []
    for root in sorted(modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append(
                        (child, iter(sorted(graph.find_modules_directly_imported_by(child))))
                    )
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    circles.append(component)
    return circles


def test_no_module_of_the_library_is_in_an_import_circle():
    graph = grimp.build_graph("algae")
    assert strongly_connected(graph, set(graph.modules)) == []


def test_the_circle_finder_finds_a_circle(copy_of_the_code, monkeypatch):
    # the check above cannot pass for want of finding: a circle made on purpose is found
    monkeypatch.syspath_prepend(str(copy_of_the_code))
    (copy_of_the_code / "algae" / "errors.py").write_text(
        (ROOT / "algae" / "errors.py").read_text() + "\nimport algae.text  # a circle\n"
    )
    (copy_of_the_code / "algae" / "text.py").write_text(
        (ROOT / "algae" / "text.py").read_text() + "\nimport algae.errors  # a circle\n"
    )
    for name in [m for m in sys.modules if m == "algae" or m.startswith("algae.")]:
        monkeypatch.delitem(sys.modules, name)
    graph = grimp.build_graph("algae", cache_dir=None)
    circles = strongly_connected(graph, set(graph.modules))
    assert any({"algae.errors", "algae.text"} <= circle for circle in circles)
