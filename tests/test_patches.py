"""The private Panel/BokehJS internals of app/patches/: as tested, or a loud failure (and
turned off, with one log line, when a server starts on anything else)."""

import logging
import time

import panel as pn
import pytest
from bokeh.document import Document

from app import patches
from app.patches import bokeh as bokeh_patches
from app.patches import bokehjs
from app.patches import guard
from app.patches import panel as panel_patches
from app.ui import widgets


def test_installed_versions_are_the_tested_ones_and_every_internal_is_as_expected():
    """Fails loudly when an upgrade changes what a workaround relies on (then re-measure the
    workaround, adapt it or drop it, and move TESTED with the pyproject bounds)."""
    patches.check_all()


def test_the_pyproject_bounds_match_the_tested_ranges():
    import tomllib
    from pathlib import Path

    deps = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml")
                         .read_text())["project"]["dependencies"]
    for package, (low, high) in guard.TESTED.items():
        spec = next(d for d in deps if d.startswith(package))
        assert f">={low[0]}.{low[1]}" in spec and f"<{high[0]}.{high[1]}" in spec, spec


def test_a_changed_debounce_internal_is_caught(monkeypatch):
    from panel.reactive import Syncable

    monkeypatch.setattr(Syncable, "_debounce", None)
    with pytest.raises(guard.InternalChanged, match=r"Syncable\._debounce is None"):
        panel_patches.check_debounce()


def test_a_changed_html_update_internal_is_caught(monkeypatch):
    monkeypatch.setattr(pn.pane.HTML, "_update", lambda self, model: None)
    with pytest.raises(guard.InternalChanged, match=r"HTML\._update\(self, ref, model\)"):
        panel_patches.check_html_update()


def test_a_missing_process_param_change_is_caught(monkeypatch):
    monkeypatch.setattr(pn.pane.HTML, "_process_param_change", None)
    with pytest.raises(guard.InternalChanged, match=r"_process_param_change is gone"):
        panel_patches.check_html_update()


def test_an_untested_version_skips_the_workarounds_with_a_warning(monkeypatch, caplog):
    monkeypatch.setattr(pn, "__version__", "2.0.0")
    guard.reset_warnings()
    assert not guard.tested("panel")
    widget = pn.widgets.FloatSlider()
    before = panel_patches.debounce_of(widget)
    with caplog.at_level(logging.WARNING, logger="vibring.internals"):
        panel_patches.respond_immediately(widget)
    assert panel_patches.debounce_of(widget) == before, "left as Panel made it"
    assert "respond_immediately skipped: panel 2.0.0 is outside the tested range" in caplog.text
    with pytest.raises(guard.InternalChanged, match=r"panel is outside the tested range"):
        patches.check_all()
    # LiveHTML falls back to Panel's own HTML pane: its text still arrives.
    live = widgets.LiveHTML("a")
    model = live.get_root(Document())
    live.object = "b & c"
    assert "b &amp; c" in model.text or "b & c" in model.text


def test_an_untested_bokeh_installs_no_browser_fix(monkeypatch):
    import bokeh

    monkeypatch.setattr(bokeh, "__version__", "3.10.0")
    guard.reset_warnings()
    doc = Document()
    bokehjs.install_stylesheet_fix(doc)
    assert "document_ready" not in doc.callbacks.js_event_callbacks


@pytest.mark.parametrize("text,expected", [("1.9.4", (1, 9)), ("3.10.0rc1", (3, 10)),
                                           ("1.10.0.dev3", (1, 10))])
def test_versions_are_read_as_major_minor(text, expected):
    assert guard.parse_version(text) == expected


def test_only_internals_uses_private_library_apis():
    """grep: the private names it patches appear in no other module of the app."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "app"
    for path in root.glob("*.py"):
        if path.name == "internals.py":
            continue
        text = path.read_text()
        for needle in ("_debounce", "_process_param_change", "def _update(",
                       "InlineStyleSheet"):
            assert needle not in text, f"{needle} in app/{path.name}"


def test_the_lowest_versions_ci_runs_are_the_declared_lower_bounds():
    import re
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    deps = tomllib.loads((root / "pyproject.toml").read_text())["project"]["dependencies"]
    lowest = dict(line.split("==") for line in (root / ".ci" / "constraints-lowest.txt")
                  .read_text().splitlines() if line and not line.startswith("#"))
    for dep in deps:
        name, low = re.match(r"([a-z]+)>=([\d.]+)", dep).groups()
        assert lowest[name].startswith(low), (name, low, lowest[name])


@pytest.mark.slow
def test_a_page_registers_no_jslinks_and_a_closed_explorer_goes():
    """Panel's jslinks stay in its global registry (the editable sliders' did, and kept every
    session's explorer alive until workaround 5 released them): the page makes none."""
    import gc
    import weakref

    from panel.links import Callback

    from app.ui.explorer import Explorer

    before = len(Callback.registry)
    explorer = Explorer()
    explorer.show_rest()
    assert len(Callback.registry) == before
    ref = weakref.ref(explorer)
    del explorer
    # A permanent reference fails this; a transient one (a worker thread of an earlier test
    # still finishing, seen once in CI at the lowest versions) is waited out for 2 s.
    deadline = time.monotonic() + 2.0
    gc.collect()
    while ref() is not None and time.monotonic() < deadline:
        time.sleep(0.1)
        gc.collect()
    assert ref() is None, "nothing else keeps a closed explorer alive"


def test_a_changed_property_update_internal_is_caught(monkeypatch):
    from panel.reactive import Reactive

    def uses_params_for_more(self, *events, doc):
        params, _ = self._design.params(self, doc)
        changes = {event.name: event.new for event in events}
        if 'stylesheets' in changes and 'stylesheets' in params:
            changes['stylesheets'] = params['stylesheets'] + changes['stylesheets']
        changes.update(params)
        return self._process_param_change(changes)

    monkeypatch.setattr(Reactive, "_update_properties", uses_params_for_more)
    with pytest.raises(guard.InternalChanged, match=r"_update_properties no longer uses"):
        panel_patches.check_property_updates()


def test_lean_property_updates_send_the_same_properties():
    """With the lookup skipped, a value change sends what Panel's own path sends, and a
    stylesheet change still gets the design's stylesheets in front of its own."""
    from panel.reactive import Reactive

    assert panel_patches.install_lean_property_updates()
    lean = Reactive._update_properties
    full = lean.vibring_original
    slider = pn.widgets.FloatSlider(start=0, end=1, value=0.5)
    doc = Document()
    slider.get_root(doc)
    events = []
    slider.param.watch(lambda *changed: events.extend(changed), ["value", "stylesheets"])
    slider.param.update(value=0.75, stylesheets=[":host { color: red; }"])
    by_name = {event.name: event for event in events}
    value = lean(slider, by_name["value"], doc=doc)
    assert value == full(slider, by_name["value"], doc=doc) == {"value": 0.75}
    def sheets(properties):  # Panel makes a new model for each imported sheet: by URL
        return [getattr(sheet, "url", sheet) for sheet in properties["stylesheets"]]

    styled = sheets(lean(slider, by_name["stylesheets"], doc=doc))
    assert styled == sheets(full(slider, by_name["stylesheets"], doc=doc))
    assert len(styled) > 1 and styled[-1] == ":host { color: red; }"


def test_cached_class_defaults_are_bokehs_own():
    """Every Bokeh model class gets the same overridden defaults from the cache as Bokeh
    computes, once per class; a model built with the cache still has its class's overrides
    (a figure's ``width`` default is 600, overriding LayoutDOM's ``None``)."""
    from bokeh.core.has_props import HasProps
    from bokeh.model import Model
    from bokeh.plotting import figure

    assert bokeh_patches.install_class_defaults_cache()
    cached = HasProps.__dict__["_overridden_defaults"].__func__
    compute = cached.vibring_original
    classes = list(Model.model_class_reverse_map.values())
    assert len(classes) > 200
    for cls in classes:
        assert cls._overridden_defaults() == compute(cls), cls
        assert cls._overridden_defaults() is cls._overridden_defaults()  # computed once
    assert figure().width == 600 and figure().height == 600


def test_cached_unstable_defaults_are_bokehs_own():
    """Whether each property of each Bokeh model class has a default made anew per model:
    the cache answers as Bokeh does, for every class and property."""
    from bokeh.core.property.descriptors import PropertyDescriptor
    from bokeh.model import Model

    assert bokeh_patches.install_class_defaults_cache()
    cached = PropertyDescriptor.has_unstable_default
    compute = cached.vibring_original
    pairs = 0
    for cls in Model.model_class_reverse_map.values():
        if getattr(cls, "__abstract__", False) or cls.__view_module__.startswith("panel"):
            continue
        try:
            model = cls()
        except Exception:  # a model that needs arguments
            continue
        for name in cls.properties():
            descriptor = cls.lookup(name)
            if type(descriptor).has_unstable_default is not cached:  # an alias: its target's
                continue
            assert descriptor.has_unstable_default(model) == compute(descriptor, model), (
                cls, name)
            pairs += 1
    assert pairs > 5000


def _built_models():
    """One model of every Bokeh class that builds without arguments (Panel's left out)."""
    from bokeh.model import Model

    for cls in Model.model_class_reverse_map.values():
        if getattr(cls, "__abstract__", False) or cls.__view_module__.startswith("panel"):
            continue
        try:
            yield cls()
        except Exception:  # a model that needs arguments
            continue


def test_cached_stable_defaults_are_bokehs_own_and_each_models_own():
    """A property left at a stable default reads as Bokeh prepares it, for every class and
    property; one that can be changed in place is each model's own copy, so that changing
    one model's leaves another's as it was."""
    from bokeh.core.property.descriptors import PropertyDescriptor, UnsetValueError

    assert bokeh_patches.install_class_defaults_cache()
    cached = PropertyDescriptor.instance_default
    compute = cached.vibring_original
    pairs, copied = 0, 0
    for model in _built_models():
        other = type(model)()
        for name in type(model).properties():
            descriptor = type(model).lookup(name)
            if (getattr(type(descriptor), "instance_default", None) is not cached
                    or descriptor.has_unstable_default(model)):
                continue
            try:
                first, second = getattr(model, name), getattr(model, name)
            except UnsetValueError:  # (Bokeh's Undefined: no value to read)
                continue
            assert repr(first) == repr(compute(descriptor, model)), (type(model), name)
            if not bokeh_patches._immutable(first):
                assert first is not second and first is not getattr(other, name)
                if isinstance(first, list):
                    first.append("changed")
                    assert "changed" not in getattr(other, name), (type(model), name)
                copied += 1
            pairs += 1
    assert pairs > 5000 and copied > 50, (pairs, copied)


def test_a_themed_model_gets_its_themes_default_with_the_cache():
    from bokeh.document import Document
    from bokeh.plotting import figure
    from bokeh.themes import Theme

    assert bokeh_patches.install_class_defaults_cache()
    assert figure().outline_line_alpha == 1.0  # the class's, now cached
    doc = Document()
    doc.theme = Theme(json={"attrs": {"Plot": {"outline_line_alpha": 0.25}}})
    themed = figure()
    doc.add_root(themed)
    assert themed.outline_line_alpha == 0.25
    assert figure().outline_line_alpha == 1.0


def test_an_instance_default_internal_that_reads_the_instance_is_caught(monkeypatch):
    from bokeh.core.property.descriptors import PropertyDescriptor

    def per_instance(self, obj):
        return obj._property_values.get(self.name)

    monkeypatch.setattr(PropertyDescriptor, "instance_default", per_instance)
    with pytest.raises(guard.InternalChanged, match=r"instance_default no longer prepares"):
        bokeh_patches.check_class_defaults()


def test_a_changed_class_defaults_internal_is_caught(monkeypatch):
    from bokeh.core.property.bases import Property

    def shares_the_default(self, cls, name, theme_overrides, *, no_eval=False):
        overrides = cls._overridden_defaults()
        return overrides.get(name, self._raw_default(no_eval=no_eval))

    monkeypatch.setattr(Property, "themed_default", shares_the_default)
    with pytest.raises(guard.InternalChanged, match=r"themed_default no longer copies"):
        bokeh_patches.check_class_defaults()


def test_a_class_defaults_internal_that_reads_the_instance_is_caught(monkeypatch):
    from bokeh.core.has_props import HasProps

    def per_instance(self):
        return dict(getattr(self, "__overridden_defaults__", {}))

    monkeypatch.setattr(HasProps, "_overridden_defaults", classmethod(per_instance))
    with pytest.raises(guard.InternalChanged, match=r"_overridden_defaults no longer"):
        bokeh_patches.check_class_defaults()


def test_an_unstable_default_internal_that_reads_the_instance_is_caught(monkeypatch):
    from bokeh.core.property.descriptors import PropertyDescriptor

    def per_instance(self, obj):
        return self.property._may_have_unstable_default() or self.name in obj._property_values

    monkeypatch.setattr(PropertyDescriptor, "has_unstable_default", per_instance)
    with pytest.raises(guard.InternalChanged, match=r"has_unstable_default no longer"):
        bokeh_patches.check_class_defaults()


def test_text_boxes_and_menus_send_their_help_as_plain_text():
    """Internals 11: the help is the tooltip's text itself (no Markdown HTML model under
    it), in Panel's tooltip position and style; a later description replaces it, and an
    empty one removes it."""
    from bokeh.document import Document
    from bokeh.models import Tooltip

    for widget in (widgets.TextBox(value="1", description="Valid: (0, 1e+07] N/µm."),
                   widgets.Choice(options=["a", "b"], description="A <b>menu</b>.")):
        model = widget.get_root(Document())
        tip = model.description
        assert isinstance(tip, Tooltip) and isinstance(tip.content, str)
        assert tip.content == widget.description and tip.position == "right"
        assert tip.stylesheets == [widgets.TOOLTIP_CSS]
        widget.description = "Another text."
        assert model.description.content == "Another text."
        widget.description = ""
        assert model.description is None
    plain = pn.widgets.TextInput(description="x")  # Panel's own: Markdown in an HTML model
    assert not isinstance(plain.get_root(Document()).description.content, str)


def test_a_changed_description_internal_is_caught(monkeypatch):
    from panel.widgets.base import Widget

    def no_tooltip(self, params):
        return params

    monkeypatch.setattr(Widget, "_process_param_change", no_tooltip)
    with pytest.raises(guard.InternalChanged, match=r"no longer turns the description"):
        panel_patches.check_text_descriptions()


@pytest.mark.slow
def test_a_stopped_test_server_leaves_the_session_count_as_it_found_it(monkeypatch):
    """A threaded server stopped with a session still open (a plain GET's, unused) has it
    counted closed, so the next server of the run starts from the true count (the
    collections go by it). The count is the process's: a page of another test's server may
    close meanwhile, so this server's own session is followed by its id and its server's
    event loop (public Bokeh and Panel attributes; this was private-API workaround 12)."""
    import urllib.request

    from app import headless

    from app.serve import sessions

    forgotten = []
    forget = headless.forget_sessions
    monkeypatch.setattr(headless, "forget_sessions",
                        lambda ids: (forgotten.extend(ids), forget(ids)))
    before = sessions.open_sessions()
    with headless.served_explorer() as url:
        with urllib.request.urlopen(url + "/", timeout=60) as r:
            assert r.status == 200
    assert len(forgotten) == 1, "the GET's session was still open when the server stopped"
    assert sessions.was_closed(forgotten[0])
    assert sessions.open_sessions() <= before


@pytest.fixture
def page_document():
    """The explorer's whole page in a document, as a session's (``vibring serve``)."""
    from panel.io.state import set_curdoc

    from app.ui.page import create_app

    doc = Document()
    with set_curdoc(doc):
        template = create_app()
        template.server_doc(doc)
    return doc, template.explorer


def _patch_both_ways(events):
    """The ``PATCH-DOC`` of ``events`` made by Bokeh's own ``create`` and by the lean one, from
    the same document state (each flushes what it sent), as comparable JSON."""
    import json

    from bokeh.protocol.messages.patch_doc import patch_doc

    doc = events[0].document
    new = set(doc.models._new_models)
    lean = patch_doc.__dict__["create"].__func__
    original = getattr(lean, "vibring_original", lean)
    out = []
    for create in (original, lean):
        doc.models._new_models = set(new)
        msg = create(patch_doc, events)
        text = json.dumps(msg.content, sort_keys=True, default=lambda o: "<buffer>")
        out.append((text, [bytes(b.data) for b in msg.buffers],
                    set(doc.models._new_models)))
    return out


@pytest.mark.slow
def test_a_lean_patch_is_bokehs_own_message(page_document):
    """A κ step and a change that brings new models: the same message, the same models left
    to sync, whichever serializer made it."""
    from bokeh.models import Range1d, Title

    bokeh_patches.install_lean_patch_serializer()
    doc, explorer = page_document
    events = []
    doc.on_change(lambda event: events.append(event))
    doc.models.flush_synced()  # as once the page has pulled its document
    explorer.controls.widgets["kappa"].value = 0.75
    assert len(events) > 3, "the κ step changed the page"
    bokehs, ours = _patch_both_ways(events)
    assert ours == bokehs
    events.clear()
    figure = explorer.plots.figures["loss"]
    figure.title = Title(text="new title")
    figure.x_range = Range1d(1.0, 2.0)
    bokehs, ours = _patch_both_ways(events)
    assert ours == bokehs
    assert '"type": "object"' in ours[0] and '"name": "Title"' in ours[0], "sent in full"
    assert ours[2] == bokehs[2]


def test_a_changed_patch_serializer_internal_is_caught(monkeypatch):
    from bokeh.core.serialization import Serializer

    def get_ref(self, obj):
        return self._references.get(getattr(obj, "id", None))

    monkeypatch.setattr(Serializer, "get_ref", get_ref)
    with pytest.raises(guard.InternalChanged, match=r"Serializer.get_ref no longer"):
        bokeh_patches.check_patch_serializer()


def _busy_events_of_a_change(monkeypatch) -> list:
    """The busy events Panel records while a slider processes a browser change."""
    from panel.io.state import state

    seen = []
    monkeypatch.setattr(type(state), "_add_busy_event", lambda self, event_id: seen.append(
        event_id))
    slider = pn.widgets.FloatSlider(start=0.0, end=1.0, value=0.2)
    slider._process_events({"value": 0.4})
    assert slider.value == 0.4, "the change was processed"
    return seen


def test_a_browser_change_is_not_counted_busy(monkeypatch):
    panel_patches.install_no_busy_count()
    assert _busy_events_of_a_change(monkeypatch) == []


def test_without_the_fix_panel_counts_every_change_busy(monkeypatch):
    from panel.reactive import Syncable

    monkeypatch.setattr(Syncable, "_busy__ignore", [])
    assert len(_busy_events_of_a_change(monkeypatch)) == 1


def test_a_changed_busy_count_internal_is_caught(monkeypatch):
    from panel.reactive import Syncable

    def process_events(self, events):
        self.param.update(**events)

    monkeypatch.setattr(Syncable, "_process_events", process_events)
    with pytest.raises(guard.InternalChanged, match=r"_busy__ignore"):
        panel_patches.check_busy_count()


# -- checked when the server starts ------------------------------------------------------------
@pytest.mark.server
def test_a_changed_internal_turns_its_workaround_off_at_start_and_the_page_is_served(
        monkeypatch, caplog):
    """A check that fails when the server starts turns that workaround off with one log line
    (not again at its first use); the others stay on and the explorer is served."""
    import urllib.request

    from app.headless import served_explorer

    def changed():
        raise guard.InternalChanged("Panel no longer counts busy events as tested")

    monkeypatch.setattr(guard, "turned_off", {})
    monkeypatch.setattr(patches, "check_busy_count", changed)
    caplog.set_level(logging.WARNING, logger="vibring.internals")
    with served_explorer() as url:
        with urllib.request.urlopen(url + "/", timeout=60) as answer:
            assert answer.status == 200 and "<title>vibring" in answer.read().decode()
    assert set(guard.turned_off) == {"no busy count"}
    lines = [r.getMessage() for r in caplog.records if "turned off" in r.getMessage()]
    assert lines == ["workaround 'no busy count' turned off at start: InternalChanged: Panel "
                     "no longer counts busy events as tested"]
    assert panel_patches.install_no_busy_count() is False
    widget = pn.widgets.FloatSlider(start=0, end=1)
    panel_patches.respond_immediately(widget)  # the others stay on
    assert set(panel_patches.debounce_of(widget)) == {0}


@pytest.mark.server
@pytest.mark.slow
def test_a_server_on_an_untested_panel_says_which_workarounds_it_turned_off_and_serves():
    """``vibring serve`` on a Panel it was not tested on (the version it reads is 1.99.0):
    each Panel workaround is named off in the log as the server starts, and the page works."""
    import subprocess
    import sys
    import urllib.request

    from app.headless import free_port, wait_until_live

    port = free_port()
    code = ("import panel; panel.__version__ = '1.99.0'; from app.cli import main; "
            f"raise SystemExit(main(['serve', '--port', '{port}']))")
    server = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    try:
        wait_until_live(f"http://127.0.0.1:{port}/liveness", timeout=60)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=60) as answer:
            assert answer.status == 200 and "<title>vibring" in answer.read().decode()
    finally:
        server.terminate()
        log, _ = server.communicate(timeout=30)
    off = [line for line in log.splitlines() if "turned off at start" in line]
    panel_workarounds = [w for w, (package, _) in patches.workaround_checks().items()
                         if package == "panel"]
    assert len(off) == len(panel_workarounds) >= 6, log
    for name in panel_workarounds:
        assert any(f"'{name}' turned off at start: panel 1.99.0 is outside the tested range"
                   in line for line in off), name
    assert "Traceback" not in log


# -- the private names the app touches ---------------------------------------------------------
#: Where a private name of Panel, Bokeh or Tornado may be touched: the patches, and the
#: widgets the app defines on Panel's (issue 26).
QUARANTINE = ("app/patches/", "app/ui/widgets.py")
#: Distinct private library names touched today (issue 26 asks at most 8); a ratchet: the
#: count may fall, not grow.
MOST_PRIVATE_NAMES = 8
#: Underscored names a library documents as its extension points (Panel's ``JSComponent``
#: takes its script as ``_esm``, a built one as ``_bundle``, its CSS as ``_stylesheets``):
#: not private.
DOCUMENTED = {"_esm", "_bundle", "_stylesheets"}


def private_library_names() -> dict[str, set]:
    """Each private (single-underscore) name of a library the app touches → the files that
    touch it: attributes read or written on anything but the app's own objects, names
    imported from a library, names given to ``getattr``/``setattr``/``hasattr`` or looked up
    in a ``__dict__``, and methods of a class built on a library's (or mixed into one) that
    override a private name of it."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    trees = {str(p.relative_to(root)): ast.parse(p.read_text())
             for p in [*(root / "app").rglob("*.py"), *(root / "vibring_core").rglob("*.py")]}
    classes = {node.name: node for tree in trees.values() for node in ast.walk(tree)
               if isinstance(node, ast.ClassDef)}

    def base_names(node):
        # A dotted base (``pn.pane.HTML``) is a library's, whatever the app calls its own.
        return [b.id if isinstance(b, ast.Name) else "library:" + b.attr
                if isinstance(b, ast.Attribute) else "" for b in node.bases]

    # A class is the app's own unless it is built on a library's class or mixed into one.
    facing = {name for name, node in classes.items()
              if any(b not in classes and b not in ("object", "") for b in base_names(node))}
    grown = True
    while grown:  # mixins of a facing class, and classes built on one, face it too
        more = {b for name in facing for b in base_names(classes[name]) if b in classes}
        more |= {name for name, node in classes.items()
                 if any(b in facing for b in base_names(node))}
        grown = not more <= facing
        facing |= more
    own = set()  # names the app defines for itself
    for tree in trees.values():
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):  # (overrides are counted below)
                own.update(n.name for n in node.body
                           if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))
            if isinstance(node, ast.ClassDef):
                own.add(node.name)
            elif isinstance(node, ast.arg):
                own.add(node.arg)
            elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                for target in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                    for n in (target.elts if isinstance(target, (ast.Tuple, ast.List))
                              else [target]):
                        if isinstance(n, ast.Name):
                            own.add(n.id)
                        elif (isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
                              and n.value.id in ("self", "cls")):
                            own.add(n.attr)
        for node in tree.body:  # module-level functions
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                own.add(node.name)

    def library_bases(where, name) -> list:
        """The library classes a project class is built on, or (a mixin) is mixed into."""
        import importlib
        import inspect as inspect_module

        module = importlib.import_module(
            ".".join(Path(where).with_suffix("").parts).removesuffix(".__init__"))
        cls = getattr(module, name, None)
        if not inspect_module.isclass(cls):
            return []
        users = [cls] + [c for _, c in inspect_module.getmembers(module, inspect_module.isclass)
                         if cls in c.__mro__]
        return [b for c in users for b in c.__mro__
                if not b.__module__.startswith(("app", "vibring_core")) and b is not object]

    def private(name):
        return (isinstance(name, str) and name.startswith("_") and not name.startswith("__")
                and name not in DOCUMENTED)

    out: dict[str, set] = {}
    for where, tree in trees.items():
        if not where.startswith("app"):
            continue
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Attribute):
                names = [node.attr]
            elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] not in (
                    "app", "vibring_core"):
                names = [a.name for a in node.names]
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
                  and len(node.args) > 1 and isinstance(node.args[1], ast.Constant)):
                names = [node.args[1].value]
            elif (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Attribute)
                  and node.value.attr == "__dict__" and isinstance(node.slice, ast.Constant)):
                names = [node.slice.value]
            elif isinstance(node, ast.ClassDef) and node.name in facing:
                library = library_bases(where, node.name)
                for n in node.body:  # a method overriding a library class's private one
                    if (isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and private(n.name)
                            and any(hasattr(base, n.name) for base in library)):
                        out.setdefault(n.name, set()).add(where)
                continue
            for name in names:
                if private(name) and name not in own:
                    out.setdefault(name, set()).add(where)
    return out


def test_private_library_names_are_touched_only_in_the_quarantine_and_counted():
    names = private_library_names()
    outside = {n: sorted(p for p in paths if not p.startswith(QUARANTINE))
               for n, paths in names.items()}
    assert {n: p for n, p in outside.items() if p} == {}
    assert {"_debounce", "_update", "_process_param_change"} <= set(names)
    assert len(names) <= MOST_PRIVATE_NAMES, sorted(names)


def test_no_html_of_the_page_typesets_tex_and_the_page_asks_for_no_mathjax():
    """Every HTML model of a page, its later parts and opened cards included, has math off
    (a user's ``$$…$$`` is shown as written), so that the page's scripts leave out MathJax
    (workaround 17)."""
    import panel as pn
    import panel.io.resources as resources
    from bokeh.document import Document
    from bokeh.resources import Resources
    from panel.models.markup import HTML as PanelHTML

    from app.patches.panel import install_mathjax_if_used
    from app.ui.explorer import Explorer

    doc = Document()
    explorer = Explorer()
    page = pn.Column(explorer)
    page.server_doc(doc)
    explorer.show_rest()
    cards = page.select(pn.Card)
    assert len(cards) > 5
    for card in cards:  # a lazy card's contents join the page when it is opened
        card.collapsed = False
    htmls = [m for m in doc.models if isinstance(m, PanelHTML)]
    assert len(htmls) > 20
    assert [m.name or m.text[:40] for m in htmls if not m.disable_math] == []
    saved = resources._panel_use_mathjax
    try:
        assert install_mathjax_if_used()
        bundle = resources.bundle_resources(doc.roots, Resources(mode="server"))
    finally:
        resources._panel_use_mathjax = saved
    assert bundle.js_files and not any("mathjax" in str(f) for f in bundle.js_files)
