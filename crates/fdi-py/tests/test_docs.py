"""Every keyword of the package's functions is documented in NumPy style (what help()
shows), and the type stubs have the functions' signatures."""

import ast
import inspect
import pathlib

import pytest

import fdi

STUBS = pathlib.Path(__file__).resolve().parents[1] / "fdi.pyi"
CALLS = [
    fdi.identify,
    fdi.design,
    fdi.synthesize,
    fdi.simulate,
    fdi.Detector.calibrate,
    fdi.Detector.monitor,
    fdi.Detector.stream,
    fdi.Detector.residuals,
    fdi.Detector.save,
    fdi.Detector.load,
    fdi.Detector.from_json,
    fdi.Model.save,
    fdi.Model.load,
    fdi.Model.from_matrices,
    fdi.Model.simulate,
    fdi.Model.from_json,
    fdi.Stream.push,
]


@pytest.mark.parametrize("f", CALLS, ids=lambda f: f.__qualname__)
def test_every_keyword_is_documented(f):
    doc = f.__doc__
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc, doc
    documented = set()
    for line in doc.splitlines():
        if " : " in line and not line.startswith(" "):
            for name in line.split(" : ")[0].split(","):
                documented.add(name.strip())
    names = [p for p in inspect.signature(f).parameters if p not in ("self",)]
    missing = [p for p in names if p not in documented]
    assert not missing, f"{f.__qualname__}: {missing} undocumented"


def _stub_functions():
    tree = ast.parse(STUBS.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    out[f"{node.name}.{item.name}"] = item
    return out


@pytest.mark.parametrize("f", CALLS, ids=lambda f: f.__qualname__)
def test_the_stubs_have_the_signatures(f):
    stub = _stub_functions()[f.__qualname__]
    args = stub.args
    stub_names = [a.arg for a in args.posonlyargs + args.args + args.kwonlyargs if a.arg != "self"]
    names = [p for p in inspect.signature(f).parameters if p != "self"]
    assert stub_names == names, f"{f.__qualname__}: stub {stub_names}, runtime {names}"
