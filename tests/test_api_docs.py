"""docs/api.md documents the public API as it is: every name in `calib.__all__` and
`model.__all__` (read when the test runs, so a name added there must be documented), each
function with its real parameters, and every field of Fit and Diagnosis, in the docs and in
their docstrings (`help`)."""

import dataclasses
import inspect
import re
from pathlib import Path

import pytest

import calib
import model

API = Path(__file__).resolve().parents[1] / "docs" / "api.md"
PUBLIC = [(mod, name) for mod in (calib, model) for name in mod.__all__]


def headings() -> dict[str, str]:
    """{qualified name: the heading's text after it} of every "### `name...`" heading."""
    out = {}
    for line in API.read_text().splitlines():
        m = re.match(r"### `([\w.]+)(.*)`\s*$", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


def parameter_names(text: str) -> list[str]:
    """The names in a "(a, b=1, *, c=(1, 2)) -> T" heading, defaults and markers dropped."""
    inner = text[text.index("(") + 1:text.rindex(")")] if "(" in text else ""
    inner = inner[:_closing(inner)]
    names, depth, part = [], 0, ""
    for ch in inner + ",":
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == "," and depth == 0:
            name = part.split("=")[0].split(":")[0].strip().lstrip("*")
            if name and name != "/":
                names.append(name)
            part = ""
        else:
            part += ch
    return names


def _closing(inner: str) -> int:
    """Where the parameter list's own closing parenthesis is (before any "-> T(...)")."""
    depth = 0
    for i, ch in enumerate(inner):
        depth += ch in "([{"
        depth -= ch in ")]}"
        if depth < 0:
            return i
    return len(inner)


def section(name: str) -> str:
    """The text under the heading of `name`, up to the next heading."""
    text = API.read_text()
    start = text.index(f"### `{name}")
    end = text.find("\n#", start + 1)
    return text[start:end if end > 0 else len(text)]


@pytest.mark.parametrize("mod, name", PUBLIC, ids=[f"{m.__name__}.{n}" for m, n in PUBLIC])
def test_every_public_name_is_documented(mod, name):
    """A heading per public name; a function's heading lists its real parameters in order."""
    documented = headings()
    qualified = f"{mod.__name__}.{name}"
    assert qualified in documented, f"docs/api.md has no heading for {qualified}"
    obj = getattr(mod, name)
    if inspect.isfunction(obj):
        assert parameter_names(documented[qualified]) == \
            list(inspect.signature(obj).parameters), documented[qualified]


@pytest.mark.parametrize("cls", [calib.Fit, calib.Diagnosis], ids=["Fit", "Diagnosis"])
def test_every_field_of_fit_and_diagnosis_is_documented(cls):
    """Each dataclass field (and each property of Fit) is in docs/api.md's section of the
    class, named in the class's docstring, which help(calib.Fit) shows, and in dir(cls)."""
    text, doc = section(f"calib.{cls.__name__}"), inspect.getdoc(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    names += [k for k, v in vars(cls).items() if isinstance(v, property)]
    for name in names:
        assert f"`{name}`" in text, f"docs/api.md's {cls.__name__} lacks `{name}`"
        assert re.search(rf"\b{name}\b", doc), f"{cls.__name__}'s docstring lacks {name}"
        assert name in dir(cls)
    assert "Fit" in inspect.getdoc(calib.fit).split("Returns", 1)[-1]
