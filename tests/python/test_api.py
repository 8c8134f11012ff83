"""The public API is documented: docstrings on everything, type stubs covering every name."""
import ast
import pathlib

import pystarsim as ps
import pystarsim._core as core

STUBS = pathlib.Path(ps.__file__).with_name("_core.pyi")


def public(obj):
    return [k for k in vars(obj) if not k.startswith("_")]


def stub_names():
    tree = ast.parse(STUBS.read_text())
    names = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for b in node.body:
                if isinstance(b, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    members.add(b.name)
                elif isinstance(b, ast.AnnAssign) and isinstance(b.target, ast.Name):
                    members.add(b.target.id)
            names[node.name] = members
        elif isinstance(node, ast.FunctionDef):
            names[node.name] = None
    return names


def test_every_public_object_and_member_has_a_docstring():
    missing = []
    for n in ps.__all__:
        o = getattr(ps, n)
        if callable(o) and not (o.__doc__ or "").strip():
            missing.append(n)
        if isinstance(o, type) and o.__module__.startswith("pystarsim"):
            for k in public(o):
                if not (getattr(getattr(o, k), "__doc__", None) or "").strip():
                    missing.append(n + "." + k)
    assert not missing


def test_the_type_stubs_name_every_function_class_and_member():
    stubs = stub_names()
    missing = []
    for n in public(core):
        o = getattr(core, n)
        if isinstance(o, type(core)):
            continue  # the _bench submodule
        if n not in stubs:
            missing.append(n)
        elif isinstance(o, type) and stubs[n] is not None and not issubclass(o, Exception):
            missing += [n + "." + k for k in public(o) if k not in stubs[n]]
    assert not missing, missing
    for n in ps.__all__:
        assert hasattr(ps, n)
