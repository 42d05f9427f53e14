"""The README against the code: stated scene defaults, length, links and CLI names.

The README's annotated scene (its first ```toml block) states a default with a commented
assignment, ``# key = value``, inside the table it belongs to; ``# [table]`` lines name
commented-out tables, and ``kind = "..."`` lines (commented or not) say which geometry, hardening
or boundary-condition kind the defaults below them belong to. Every stated default is checked two
ways where the code has a plain default: against the dataclass field (``scene/settings.py``), and
through the scene loader (a scene without the key must equal the same scene with the key set to
the stated value). A test feeds doctored README texts to the same checker and expects it to fail.
"""
from __future__ import annotations

import re
import tomllib
from dataclasses import MISSING, fields
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_LINES = 300

# Subcommands the README documents that another branch adds (issue 11: `demfem bench`). The lead
# removes a name from this set once its subcommand is merged; test_pending_subcommands_are_pending
# fails as soon as a pending name exists in the parser, so the set cannot silently go stale.
PENDING_SUBCOMMANDS = set()

_HEADER = re.compile(r"^\s*(?:#\s*)?\[\[?\s*([A-Za-z_][\w.]*)\s*\]\]?\s*(?:#.*)?$")
_DEFAULT = re.compile(r"^\s*#\s*([A-Za-z_]\w*)\s*=\s*(.+?)\s*$")
_KIND = re.compile(r"^\s*(?:#\s*)?kind\s*=\s*(\"[^\"]*\")")


# --------------------------------------------------------------------------- parsing
def _toml_block(text: str) -> str:
    m = re.search(r"```toml\n(.*?)```", text, re.DOTALL)
    if not m:
        raise AssertionError("README: no ```toml block (the annotated scene)")
    return m.group(1)


def _value(rest: str, where: str):
    """The TOML value at the start of ``rest`` (a trailing ``# comment`` allowed)."""
    cuts = [len(rest)] + [m.start() for m in re.finditer(r"\s#", rest)]
    for cut in sorted(set(cuts), reverse=True):
        try:
            return tomllib.loads("v = " + rest[:cut])["v"]
        except tomllib.TOMLDecodeError:
            continue
    raise AssertionError(f"README {where}: the stated default {rest!r} is not a TOML value")


def stated_defaults(text: str) -> list[tuple[str, str | None, str, object, int]]:
    """(table, kind, key, value, line number) of every ``# key = value`` in the annotated scene."""
    block = _toml_block(text)
    start = text[: text.index(block)].count("\n") + 1
    table, kind, out = None, None, []
    for n, line in enumerate(block.splitlines(), start):
        h = _HEADER.match(line)
        if h:
            table, kind = h.group(1), None
            continue
        k = _KIND.match(line)
        if k:
            kind = tomllib.loads("v = " + k.group(1))["v"]
            continue
        d = _DEFAULT.match(line)
        if d and table is not None:
            out.append((table, kind, d.group(1), _value(d.group(2), f"line {n}"), n))
    return out


# --------------------------------------------------------------------------- the checker
def _material():
    return {"name": "m", "rho": 1000.0, "E": 1e9, "nu": 0.3}


# A minimal valid geometry of each kind, and a support that exists on it.
_GEOMETRY = {
    "rectangle": ({"kind": "rectangle", "x1": 2.0, "y1": 1.0}, {"part": "bottom", "kind": "fixed"}),
    "disc": ({"kind": "disc", "radius": 1.0}, {"part": "outer", "kind": "fixed"}),
    "annulus": ({"kind": "annulus", "inner_radius": 0.5, "outer_radius": 1.0}, {"part": "outer", "kind": "fixed"}),
    "plate_with_hole": ({"kind": "plate_with_hole", "width": 2.0, "height": 2.0, "radius": 0.2},
                        {"part": "left", "kind": "fixed"}),
    "polygon": ({"kind": "polygon", "vertices": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]},
                {"part": "edge0", "kind": "fixed"}),
    "periodic": ({"kind": "periodic", "width": 1.0, "height": 1.0}, {"kind": "macro_strain", "exx": 1e-3}),
}
_HARDENING = {"linear": {}, "perfect": {}, "power": {}, "voce": {"saturation": 3e8},
              "table": {"ep": [0.0, 0.1], "sy": [2.5e8, 3e8]}}


def _base(geometry_kind: str = "rectangle") -> dict:
    geo, bc = _GEOMETRY[geometry_kind]
    return {"materials": [_material()], "geometry": dict(geo), "bc": [dict(bc)]}


def _locate(d: dict, table: str, kind: str | None, where: str) -> dict:
    """The table of scene dict ``d`` that a default of README ``table`` (and ``kind``) sets."""
    if table in ("scene", "physics", "loading", "dem", "fem"):
        return d.setdefault(table, {})
    if table == "geometry":
        return d["geometry"]
    if table == "materials":
        return d["materials"][0]
    if table == "materials.hardening":
        if kind not in _HARDENING:
            raise AssertionError(f"README {where}: hardening default under unknown kind {kind!r}")
        m = d["materials"][0]
        m["yield_stress"] = 2.5e8
        m["hardening"] = {"kind": kind, **_HARDENING[kind]}
        return m["hardening"]
    raise AssertionError(f"README {where}: no rule to check a default in table [{table}]")


def check_defaults(text: str) -> int:
    """Raise AssertionError naming the first stated default that differs from the code's; return
    the number of defaults checked."""
    from scene import DemSettings, FemSettings, Physics
    from scene.scene import scene_from_dict

    classes = {"physics": Physics, "dem": DemSettings, "fem": FemSettings}
    found = stated_defaults(text)
    for table, kind, key, value, n in found:
        where = f"line {n}, [{table}] {key}"
        if table in classes:
            f = {f.name: f for f in fields(classes[table])}.get(key)
            if f is None:
                raise AssertionError(f"README {where}: {classes[table].__name__} has no field {key!r}")
            if isinstance(f.default, tuple) and isinstance(value, list):
                value = tuple(value)            # a TOML array states a tuple default (physics.gravity)
            if f.default is MISSING or f.default != value or type(f.default) is not type(value):
                raise AssertionError(f"README {where} = {value!r}, but {classes[table].__name__}.{key} "
                                     f"defaults to {f.default!r}")
        geometry_kind = kind if table == "geometry" else "rectangle"
        if table == "geometry" and kind not in _GEOMETRY:
            raise AssertionError(f"README {where}: geometry default under unknown kind {kind!r}")
        without, with_ = _base(geometry_kind), _base(geometry_kind)
        _locate(without, table, kind, where)
        _locate(with_, table, kind, where)[key] = value
        a, b = scene_from_dict(without), scene_from_dict(with_)
        if a != b:
            raise AssertionError(f"README {where} = {value!r}: a scene that sets it differs from one that "
                                 "leaves it out, so the code's default is something else")
    return len(found)


# --------------------------------------------------------------------------- tests: defaults
def test_stated_defaults_equal_the_code():
    n = check_defaults(README.read_text())
    assert n >= 40, f"only {n} stated defaults found: has the annotated scene lost its '# key = value' lines?"


def test_every_settings_field_has_a_stated_default():
    from scene import DemSettings, FemSettings, Physics

    stated = {(t, k) for t, _, k, _, _ in stated_defaults(README.read_text())}
    for table, cls in (("physics", Physics), ("dem", DemSettings), ("fem", FemSettings)):
        missing = [f.name for f in fields(cls) if (table, f.name) not in stated]
        assert not missing, f"README's [{table}] does not state the default of {missing}"


def test_annotated_scene_is_a_valid_scene():
    from scene.scene import scene_from_dict

    sc = scene_from_dict(tomllib.loads(_toml_block(README.read_text())))
    assert [m.name for m in sc.materials] == ["steel", "stiff"]
    assert [r.name for r in sc.regions] == ["inclusion"]
    assert sc.geometry.kind == "annulus" and sorted(sc.geometry.parts) == ["end", "inner", "outer", "start"]


def test_every_bc_kind_is_named():
    from scene.loading import BC_KINDS

    block = _toml_block(README.read_text())
    missing = [k for k in BC_KINDS if f'"{k}"' not in block]
    assert not missing, f"README's annotated scene does not name the boundary-condition kinds {missing}"


@pytest.mark.parametrize("old, new, named", [
    ("# dt_safety = 0.8 ", "# dt_safety = 0.5 ", "dt_safety"),              # the stale value of issue 10
    ("# order = 2 ", "# order = 1 ", "order"),                              # [fem]
    ("# plane = \"strain\"", "# plane = \"stress\"", "plane"),              # [physics]
    ("# checkpoint_interval = 0 ", "# checkpoint_interval = 0.0 ", "checkpoint_interval"),  # wrong type
    ("# theta = [0.0, 360.0]", "# theta = [0.0, 180.0]", "theta"),          # geometry, through the loader
    ("# quarter = false", "# quarter = true", "quarter"),                   # plate_with_hole
    ("# n = 1.0 ", "# n = 0.5 ", "n"),                                      # power hardening
    ("# programme = [[\"ramp\", 1.0, 1.0]]", "# programme = [[\"ramp\", 2.0, 1.0]]", "programme"),
    ("# seed = 0 ", "# seeds = 0 ", "seeds"),                               # a key the code does not have
])
def test_a_wrong_default_fails_the_check(old, new, named):
    text = README.read_text()
    assert old in text, f"the doctored case expects {old!r} in the README"
    with pytest.raises(AssertionError, match=rf"\b{named}\b"):
        check_defaults(text.replace(old, new, 1))


def test_parser_reads_defaults_of_commented_tables_and_kinds():
    text = "```toml\n[dem]\nspacing = 0.5\n# spacing = 0.0   # note\n# [materials.hardening]\n" \
           "# kind = \"voce\"\n# b = 1.0\n```\n"
    assert [(t, k, key, v) for t, k, key, v, _ in stated_defaults(text)] == [
        ("dem", None, "spacing", 0.0), ("materials.hardening", "voce", "b", 1.0)]
    with pytest.raises(AssertionError, match="not a TOML value"):
        stated_defaults("```toml\n[dem]\n# dt = zero\n```\n")


# --------------------------------------------------------------------------- tests: length, links
TOP_COMMANDS = [
    'python3 -m venv .venv && . .venv/bin/activate && pip install . && demfem verify --quick',
    'pip install -e ".[test]" && python -m pytest',
]


def check_length(text: str) -> int:
    n = len(text.splitlines())
    if n > MAX_LINES:
        raise AssertionError(f"README has {n} lines; the user's guide keeps to {MAX_LINES} (move detail to docs/)")
    return n


def test_readme_is_at_most_300_lines():
    text = README.read_text()
    check_length(text)
    with pytest.raises(AssertionError, match="301 lines"):
        check_length(text + "\n" * (MAX_LINES + 1 - len(text.splitlines())))


def test_the_two_commands_open_the_readme():
    """CI and the lead run exactly these two lines; their measured times follow them."""
    m = re.match(r"# demfem\n\n```bash\n(.*?)\n```\n", README.read_text(), re.DOTALL)
    assert m, "README must open with '# demfem' and a bash block of the two commands"
    assert m.group(1).splitlines() == TOP_COMMANDS


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def _headings(path: Path) -> set[str]:
    body = re.sub(r"```.*?```", "", path.read_text(), flags=re.DOTALL)   # no '# comments' of code blocks
    return {_slug(h) for h in re.findall(r"^#+\s+(.*)$", body, re.MULTILINE)}


def page_links(text: str) -> list[tuple[str, str]]:
    """(path, anchor) of every relative Markdown link or image in ``text`` (web links left out)."""
    out = []
    for m in re.finditer(r"\]\(([^)\s]+)\)", text):
        target = m.group(1)
        if re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        out.append((path, anchor))
    return out


def check_links(text: str, base: Path = ROOT, page: Path = README) -> int:
    """Every relative link of ``text`` (a page in folder ``base``) names an existing file and, with
    ``#anchor``, an existing heading of that Markdown page."""
    links = page_links(text)
    for path, anchor in links:
        target = (base / path) if path else page
        if not target.is_file():
            raise AssertionError(f"{page.name} links to {path}, which does not exist")
        if anchor and target.suffix == ".md" and anchor not in _headings(target):
            raise AssertionError(f"{page.name} links to {path}#{anchor}, but {target.name} has no such heading")
    return len(links)


def test_every_linked_doc_exists():
    text = README.read_text()
    assert check_links(text) >= 5
    for need in ("docs/model.md", "docs/verification.md", "docs/performance.md"):
        assert f"]({need}" in text, f"README does not link {need}"


def test_links_between_the_docs_pages_hold():
    pages = sorted((ROOT / "docs").glob("*.md"))
    assert {p.name for p in pages} >= {"model.md", "verification.md", "performance.md"}
    assert sum(check_links(p.read_text(), p.parent, p) for p in pages) >= 5


def test_a_broken_link_fails_the_check():
    text = README.read_text()
    with pytest.raises(AssertionError, match="does not exist"):
        check_links(text + "\n[x](docs/no-such-page.md)\n")
    with pytest.raises(AssertionError, match="no such heading"):
        check_links(text + "\n[x](docs/model.md#no-such-heading)\n")
    model = ROOT / "docs" / "model.md"
    with pytest.raises(AssertionError, match="no such heading"):
        check_links(model.read_text() + "\n[x](verification.md#nowhere)\n", model.parent, model)


def test_no_link_outside_the_repository():
    text = README.read_text()
    for page in [README] + sorted((ROOT / "docs").glob("*.md")):
        body = page.read_text()
        assert "../shared" not in body, f"{page.name} points outside the repository (../shared)"
    assert "model-notes" not in text


# --------------------------------------------------------------------------- tests: CLI names
def _subparsers():
    from benchmarks.cli import build_parser

    ap = build_parser()
    acts = [a for a in ap._actions if a.__class__.__name__ == "_SubParsersAction"]
    assert len(acts) == 1
    return acts[0].choices


def named_subcommands(text: str) -> set[str]:
    """Words after ``demfem`` in code: fenced blocks and `inline code` (prose may say "demfem does")."""
    fenced = re.findall(r"```[a-z]*\n(.*?)```", text, re.DOTALL)
    inline = re.findall(r"`([^`\n]+)`", re.sub(r"```.*?```", "", text, flags=re.DOTALL))
    return {w for code in fenced + inline for w in re.findall(r"\bdemfem\s+([a-z][a-z-]*)", code)}


def check_subcommands(text: str, pending=frozenset(PENDING_SUBCOMMANDS)) -> set[str]:
    subs = _subparsers()
    unknown = named_subcommands(text) - set(subs) - set(pending)
    if unknown:
        raise AssertionError(f"README names demfem subcommand(s) {sorted(unknown)}, which the CLI does not have "
                             f"(it has {sorted(subs)})")
    return named_subcommands(text)


def _usage_lines(text: str) -> list[str]:
    m = re.search(r"## The command line\s*```text\n(.*?)```", text, re.DOTALL)
    assert m, "README: no usage block under '## The command line'"
    return [ln for ln in m.group(1).splitlines() if ln.startswith("demfem ")]


def _script_options(module: str) -> set[str]:
    """The options a benchmark script's ``main(["--help"])`` lists (``demfem bench`` passes them on)."""
    import contextlib
    import importlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit):
        importlib.import_module(module).main(["--help"])
    return set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", buf.getvalue()))


def _verify_options() -> set[str]:
    """Options of ``python -m benchmarks.verify``, which ``demfem verify`` passes on (issue 11 makes
    the two one parser; until then the CLI's own verify parser lacks some of them)."""
    from benchmarks import verify

    build = getattr(verify, "build_parser", None)
    return set(build()._option_string_actions) if build else set()


def check_options(text: str) -> int:
    """Every --option of the usage block exists for its subcommand: in the CLI parser (``verify``:
    or in ``benchmarks.verify``'s parser); ``bench dem`` / ``bench fem``: in the scripts they run."""
    subs, n = _subparsers(), 0
    scripts = {"dem": "benchmarks.dem_speed", "fem": "benchmarks.fem_speed"}
    for line in _usage_lines(text):
        words = line.split()
        sub = words[1]
        if sub == "bench":
            known = _script_options(scripts[words[2]])
        else:
            known = set(subs[sub]._option_string_actions) | (_verify_options() if sub == "verify" else set())
        for opt in re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", line):
            n += 1
            if opt not in known:
                raise AssertionError(f"README: 'demfem {' '.join(words[1:3] if sub == 'bench' else [sub])}' "
                                     f"has no option {opt}")
    return n


def test_every_named_subcommand_exists():
    names = check_subcommands(README.read_text())
    assert {"run", "check", "verify", "report", "bench"} <= names


def test_every_usage_option_exists():
    assert check_options(README.read_text()) >= 15


def test_pending_subcommands_are_pending():
    present = PENDING_SUBCOMMANDS & set(_subparsers())
    assert not present, (f"demfem {sorted(present)} now exists: remove it from PENDING_SUBCOMMANDS in "
                         "tests/test_readme.py so the README's use of it is checked")


def test_an_unknown_subcommand_or_option_fails_the_check():
    text = README.read_text()
    with pytest.raises(AssertionError, match="frobnicate"):
        check_subcommands(text + "\nrun `demfem frobnicate`\n")
    with pytest.raises(AssertionError, match="--no-such-option"):
        check_options(text.replace("demfem report DIR", "demfem report DIR [--no-such-option]", 1))
    with pytest.raises(AssertionError, match="--no-such-size"):
        check_options(text.replace("demfem bench dem [--sizes", "demfem bench dem [--no-such-size", 1))


# --------------------------------------------------------------------------- tests: the Python quick start
def check_python_block(text: str) -> int:
    """The quick start's Python block compiles and every name it imports exists (running it takes
    a DEM and a FEM solve: the example tests do that)."""
    import ast
    import importlib

    m = re.search(r"```python\n(.*?)```", text, re.DOTALL)
    if not m:
        raise AssertionError("README: no ```python block (the quick start)")
    tree = ast.parse(m.group(1))
    n = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                importlib.import_module(a.name)
                n += 1
        elif isinstance(node, ast.ImportFrom):
            mod = importlib.import_module(node.module)
            for a in node.names:
                if not hasattr(mod, a.name):
                    raise AssertionError(f"README's quick start imports {a.name!r} from {node.module}, "
                                         "which has no such name")
                n += 1
    return n


def test_python_quick_start_imports_exist():
    assert check_python_block(README.read_text()) >= 4
    with pytest.raises(AssertionError, match="no_such_name"):
        check_python_block(README.read_text().replace("import surface_layers", "import no_such_name", 1))
