"""The package layout: no two packages of src/mcplanner import each other, and the planner never imports training."""

import ast
import itertools
import pathlib

SRC = pathlib.Path(__file__).resolve().parents[1] / 'src' / 'mcplanner'


def package_imports():
    """{package: set of other mcplanner packages it imports}, over every module of each package (any depth)."""
    out = {}
    for path in SRC.rglob('*.py'):
        parts = path.relative_to(SRC).parts
        if len(parts) < 2:
            continue  # top-level modules (storage, errors, run_folder, ...) are shared leaves
        package = parts[0]
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for name in names:
                bits = name.split('.')
                if bits[0] == 'mcplanner' and len(bits) > 1 and (SRC / bits[1]).is_dir() and bits[1] != package:
                    out.setdefault(package, set()).add(bits[1])
    return out


def test_no_two_packages_import_each_other():
    deps = package_imports()
    mutual = [(a, b) for a, b in itertools.combinations(sorted(deps), 2) if b in deps[a] and a in deps.get(b, ())]
    assert mutual == []


def test_the_planner_needs_neither_training_nor_evaluation():
    deps = package_imports()
    assert not deps['planners'] & {'training', 'evaluation', 'cli'}
    assert 'planners' not in deps['training']
