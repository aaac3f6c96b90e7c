"""The docstring contract of the public API: numpydoc sections that match the signatures, units on quantities.

In the manner of python-control's ``docstrings_test.py``: every parameter of a public function of
:mod:`vdesign.api` (and of the result classes' public methods) is documented in its Parameters section and every
documented parameter is in the signature; ``ruff check --select D`` (numpy convention) passes on the API modules.
"""

from __future__ import annotations

import inspect
import pydoc
import re
import subprocess
import sys
from pathlib import Path

import pytest

import vdesign as vd
import vdesign.api as api

ROOT = Path(__file__).resolve().parent.parent
#: The modules the D rules hold for: the API and the foundations its results and errors come from.
API_MODULES = ("vdesign/__init__.py", "vdesign/api.py", "vdesign/errors.py", "vdesign/diagnostics.py",
               "vdesign/display.py")  # fmt: skip
# the functions vdesign.api defines (load_study is vdesign.study's, documented there)
FUNCTIONS = [
    n for n in api.__all__ if inspect.isfunction(getattr(api, n)) and getattr(api, n).__module__ == api.__name__
]
RESULTS = [name for name in api.__all__ if inspect.isclass(getattr(api, name)) and hasattr(getattr(api, name),
           "_display_items")]  # fmt: skip
#: Parameter types that are physical quantities: their description names a unit in brackets ("[Hz]", "[-]").
QUANTITY = re.compile(r"\b(float|int)\b")


def _section(doc: str, title: str) -> list[str]:
    """The lines of a numpydoc section (``title`` underlined with dashes), up to the next section."""
    lines = inspect.cleandoc(doc).splitlines()
    for i, line in enumerate(lines[:-1]):
        if line.strip() == title and set(lines[i + 1].strip()) == {"-"}:
            body = []
            for following, after in zip(lines[i + 2 :], [*lines[i + 3 :], ""], strict=True):
                if following.strip() and set(after.strip()) == {"-"} and not following.startswith(" "):
                    break
                body.append(following)
            return body
    return []


def _documented(doc: str) -> dict[str, str]:
    """``{name: "type: description"}`` of a Parameters section (``a, b : float`` documents both)."""
    entries: dict[str, str] = {}
    current: list[str] = []
    for line in _section(doc, "Parameters"):
        if line and not line.startswith(" "):
            names, _, kind = line.partition(" : ")
            current = [n.strip() for n in names.split(",")]
            for name in current:
                entries[name] = kind + ":"
        elif current:
            for name in current:
                entries[name] += " " + line.strip()
    return entries


def _public_methods(cls: type) -> list[tuple[str, object]]:
    return [(n, m) for n, m in vars(cls).items() if not n.startswith("_") and inspect.isfunction(m)]


def test_the_api_lists_the_commands() -> None:
    assert {"design", "simulate", "check", "robust", "export", "report", "sweep", "identify"} <= set(FUNCTIONS)
    assert {"DesignOutcome", "PumpResult", "IdentifyOutcome", "ExportOutcome", "ReportOutcome"} <= set(RESULTS)


@pytest.mark.parametrize("name", FUNCTIONS)
def test_every_parameter_is_documented_and_every_documented_one_exists(name: str) -> None:
    function = getattr(api, name)
    doc = function.__doc__ or ""
    signature = [p for p in inspect.signature(function).parameters if p != "self"]
    documented = _documented(doc)
    assert set(signature) == set(documented), (name, signature, list(documented))
    for section in ("Returns", "Raises", "Examples"):
        assert _section(doc, section), f"{name}: no {section} section"


@pytest.mark.parametrize("name", FUNCTIONS)
def test_options_after_the_first_argument_are_keyword_only(name: str) -> None:
    parameters = list(inspect.signature(getattr(api, name)).parameters.values())
    positional = [p.name for p in parameters if p.kind is not inspect.Parameter.KEYWORD_ONLY]
    # the study (or a log, a folder) and, for export, the file written: nothing else by position
    assert len(positional) <= 2 and all(p.default is inspect.Parameter.empty for p in parameters[: len(positional)])


@pytest.mark.parametrize("name", FUNCTIONS)
def test_quantities_name_their_units(name: str) -> None:
    for parameter, text in _documented(getattr(api, name).__doc__ or "").items():
        kind = text.partition(":")[0]
        if QUANTITY.search(kind) or "sequence of float" in kind:
            assert re.search(r"\[[^\]]+\]", text), f"{name}({parameter}): a quantity without its unit: {text!r}"


@pytest.mark.parametrize("name", RESULTS)
def test_result_classes_document_their_fields_and_methods(name: str) -> None:
    cls = getattr(api, name)
    attributes = set()
    for line in _section(cls.__doc__ or "", "Attributes"):
        if line and not line.startswith(" "):
            attributes |= {n.strip() for n in line.partition(" : ")[0].split(",")}
    fields = set(cls.__dataclass_fields__)
    assert fields == attributes, (name, sorted(fields ^ attributes))
    for method_name, method in _public_methods(cls):
        doc = inspect.getdoc(method)
        assert doc, f"{name}.{method_name} has no docstring"
        signature = [p for p in inspect.signature(method).parameters if p != "self"]
        assert set(signature) == set(_documented(doc)), (name, method_name)


def test_help_shows_the_functions_own_signature_and_docstring() -> None:
    text = pydoc.render_doc(vd.design, renderer=pydoc.plaintext)
    assert "design(study: 'Study', *, verify: 'bool' = True) -> 'DesignOutcome'" in text
    assert "Size a vane or piston pump" in text and "(*args, **kwargs)" not in text
    assert vd.robust is api.robust and "Sample the ``[uncertainty]`` inputs" in pydoc.render_doc(vd.robust)


def test_ruff_docstring_rules_hold_on_the_api_modules() -> None:
    ruff = Path(sys.executable).with_name("ruff")
    if not ruff.is_file():
        pytest.skip("ruff is not installed beside this Python")
    # numpy convention from pyproject.toml; D401 (imperative first line) is not the project's style
    run = subprocess.run([str(ruff), "check", "--select", "D", "--ignore", "D401", *API_MODULES], cwd=ROOT,
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
