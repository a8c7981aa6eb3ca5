"""Bokeh workarounds (10, 14 of docs/patches.md): each one function with its check; guarded
by :mod:`.guard`."""

from __future__ import annotations

import copy
import inspect

from .guard import InternalChanged, enabled

# -- 10. Bokeh: per-class facts of each model's properties computed once ------------------------
#: Every property default Bokeh looks up (~110 000 a page build) merged the overridden
#: defaults of the model's whole class hierarchy into a new dict
#: (``HasProps._overridden_defaults``), and every model built asked each of its properties
#: whether its default must be made anew (``PropertyDescriptor.has_unstable_default``: the
#: property's type tree walked again), although both are fixed once the class exists. Both
#: are kept per class instead: a page's build and first serialization 1.20 → 1.12 s with the
#: first, 1.19 → 1.05 s more with the second (medians of 12, interleaved, in one process).
#: And every read of a property left at its default (~15 000 a session's rest here) copied,
#: validated and transformed the class's default again (``PropertyDescriptor.instance_default``
#: → ``Property.themed_default`` → ``prepare_value``), for a value that is the class's alone:
#: it is prepared once per class (an unthemed model, a stable default) and shared if it
#: cannot be changed in place, else copied as Bokeh copies it; a page's build and
#: serialization 658 → 603 ms (medians of 20, interleaved, in one process).
def install_class_defaults_cache() -> bool:
    """Compute each class's overridden defaults, each property's "unstable default" per
    class, and each stable default of an unthemed model per class, once; ``False`` where
    skipped (an untested version)."""
    if not enabled("bokeh", "class defaults cache"):
        return False
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.descriptors import PropertyDescriptor

    current = HasProps.__dict__["_overridden_defaults"].__func__
    if getattr(current, "vibring_cached", False):
        return True
    cache: dict[type, dict] = {}

    def _overridden_defaults(cls) -> dict:
        try:
            return cache[cls]
        except KeyError:
            return cache.setdefault(cls, current(cls))

    unstable = PropertyDescriptor.has_unstable_default

    def has_unstable_default(self, obj) -> bool:
        known = self.__dict__.get("_vibring_unstable")
        if known is None:  # this descriptor's first model
            known = self.__dict__.setdefault("_vibring_unstable", {})
        cls = type(obj)
        try:
            return known[cls]
        except KeyError:
            return known.setdefault(cls, unstable(self, obj))

    default_of = PropertyDescriptor.instance_default

    def instance_default(self, obj):
        # A stable default of an unthemed model is the class's: prepared (copied, validated,
        # transformed) once, then shared where it cannot be changed in place, else copied
        # (Bokeh's own copy is as shallow).
        if obj.themed_values() is not None or self.has_unstable_default(obj):
            return default_of(self, obj)
        known = self.__dict__.get("_vibring_stable")
        if known is None:
            known = self.__dict__.setdefault("_vibring_stable", {})
        try:
            value, shared = known[type(obj)]
        except KeyError:
            value = default_of(self, obj)
            shared = _immutable(value)
            known[type(obj)] = (value, shared)
        return value if shared else copy.copy(value)

    for patched, original in ((_overridden_defaults, current),
                              (has_unstable_default, unstable),
                              (instance_default, default_of)):
        patched.vibring_cached = True
        patched.vibring_original = original
    HasProps._overridden_defaults = classmethod(_overridden_defaults)
    PropertyDescriptor.has_unstable_default = has_unstable_default
    PropertyDescriptor.instance_default = instance_default
    return True


def _immutable(value) -> bool:
    """Whether ``value`` cannot be changed in place (so one object may serve every model)."""
    from bokeh.core.property.singletons import Intrinsic, Undefined

    return (value is None or value is Undefined or value is Intrinsic
            or type(value) in (bool, int, float, str)
            or (type(value) is tuple and all(_immutable(v) for v in value)))


def check_class_defaults() -> None:
    """``HasProps._overridden_defaults`` still depends on the class only (its MRO's
    ``__overridden_defaults__``), its one caller still copies what it reads, and
    ``has_unstable_default`` still depends on the property and the class's overrides only;
    ``instance_default`` still prepares a shallow copy of the class's default for an
    unthemed model, alike for two models of a class."""
    from bokeh.core.has_props import HasProps
    from bokeh.core.property.bases import Property
    from bokeh.core.property.descriptors import PropertyDescriptor

    method = HasProps.__dict__["_overridden_defaults"].__func__
    source = inspect.getsource(getattr(method, "vibring_original", method))
    body = source.split('"""')[-1].split("'''")[-1]
    if ("reversed(cls.__mro__)" not in body or "__overridden_defaults__" not in body
            or "self" in body):
        raise InternalChanged("bokeh HasProps._overridden_defaults no longer depends on the "
                              "class's MRO only")
    caller = inspect.getsource(Property.themed_default)
    if ("cls._overridden_defaults()" not in caller
            or "self._copy_default(overrides[name]" not in caller):
        raise InternalChanged("bokeh Property.themed_default no longer copies the overridden "
                              "default it reads")
    method = PropertyDescriptor.has_unstable_default
    method = getattr(method, "vibring_original", method)
    code = inspect.getsource(method)
    code = "\n".join(line for line in code.splitlines()[1:] if not line.strip().startswith("#"))
    if (code.count("obj") != 1 or "obj.__overridden_defaults__.get(self.name" not in code
            or "self.property._may_have_unstable_default()" not in code):
        raise InternalChanged("bokeh PropertyDescriptor.has_unstable_default no longer depends "
                              "on the property and its class's overrides only")
    default_of = PropertyDescriptor.instance_default
    default_of = getattr(default_of, "vibring_original", default_of)
    code = inspect.getsource(default_of)
    copied = inspect.getsource(Property)  # (its copy of a default: "return copy(default)")
    if ("self.property.themed_default(obj.__class__, self.name, obj.themed_values())"
            not in code or "return copy(default)" not in copied
            or "return self.prepare_value(cls, name, default)" not in caller):
        raise InternalChanged("bokeh PropertyDescriptor.instance_default no longer prepares "
                              "a shallow copy of the class's default when the model is "
                              "unthemed")
    # By what it does: on a figure's every model, each property's answer is its class's
    # (a fresh model of the same class answers alike), and so is its default where stable.
    from bokeh.plotting import figure

    for model in figure().references():
        other = type(model)()
        for name in model.properties():
            descriptor = type(model).lookup(name)
            if method(descriptor, model) != method(descriptor, other):
                raise InternalChanged(f"bokeh {type(model).__name__}.{name}: whether its "
                                      "default is unstable differs between two models")
            if (not method(descriptor, model) and model.themed_values() is None
                    and repr(default_of(descriptor, model)) != repr(default_of(descriptor, other))):
                raise InternalChanged(f"bokeh {type(model).__name__}.{name}: its stable "
                                      "default differs between two models")


# -- 14. Bokeh: a patch refers to the page's models without copying all their refs (``PATCH-DOC``)
#: Every update a server sends (``patch_doc.create``) first made a set of the document's ~500
#: synced models and then a ``Ref`` for each (``Serializer.__init__``), to tell which models
#: the browser already has: ~9 % of a loaded server's time (py-spy, 7 users moving κ), for
#: updates that name a handful of models. The serializer asks the document instead, for the
#: models the update names: the same test (in the document, not new since the last sync), the
#: same refs, the same message.
def _patch_serializer():
    from bokeh.core.serialization import Serializer
    from bokeh.model import Model

    class SyncedRefsSerializer(Serializer):
        """A :class:`Serializer` whose references are the document's synced models, looked
        up one at a time (``models``: the document's ``DocumentModelManager``)."""

        def __init__(self, models, **params) -> None:
            super().__init__(**params)
            self._models = models

        def _synced(self, obj) -> bool:
            if not isinstance(obj, Model):
                return False
            models = self._models
            return models.get_by_id(obj.id) is obj and obj not in models._new_models

        def has_ref(self, obj) -> bool:
            return super().has_ref(obj) or self._synced(obj)

        def get_ref(self, obj):
            ref = super().get_ref(obj)
            if ref is None and self._synced(obj):
                ref = obj.ref
                self.add_ref(obj, ref)
            return ref

    return SyncedRefsSerializer


def install_lean_patch_serializer() -> bool:
    """Create each ``PATCH-DOC`` with :func:`_patch_serializer`'s serializer; ``False`` where
    skipped (an untested version)."""
    if not enabled("bokeh", "lean patch serializer"):
        return False
    from bokeh.document.json import PatchJson
    from bokeh.protocol.messages.patch_doc import patch_doc

    # Installed once per process: the class is marked, not the method (a test may wrap the
    # method meanwhile to watch what is sent, and a server started later keeps its wrapper).
    if patch_doc.__dict__.get("vibring_lean_create") is not None:
        return True
    original = patch_doc.__dict__["create"].__func__
    serializer_class = _patch_serializer()

    def create(cls, events, **metadata):
        header = cls.create_header()
        if not events:
            raise ValueError("PATCH-DOC message requires at least one event")
        docs = {event.document for event in events}
        if len(docs) != 1:
            raise ValueError("PATCH-DOC message configured with events for more than one "
                             "document")
        [doc] = docs
        serializer = serializer_class(doc.models)
        patch_json = PatchJson(events=serializer.encode(events))
        doc.models.flush_synced(lambda model: not serializer.has_ref(model))
        msg = cls(header, metadata, patch_json)
        msg.add_buffers(*serializer.buffers)
        return msg

    create.vibring_original = original
    patch_doc.create = classmethod(create)
    patch_doc.vibring_lean_create = create
    return True


def check_patch_serializer() -> None:
    """``patch_doc.create`` is still the body above with Bokeh's serializer over the synced
    references; the serializer still keeps its refs by ``id`` behind ``get_ref``/``has_ref``;
    the synced references are still the document's models not new since the last sync."""
    from bokeh.core.serialization import Serializer
    from bokeh.document.models import DocumentModelManager
    from bokeh.protocol.messages.patch_doc import patch_doc

    create = patch_doc.__dict__["create"].__func__
    source = inspect.getsource(getattr(create, "vibring_original", create))
    for text in ("serializer = Serializer(references=doc.models.synced_references)",
                 "patch_json = PatchJson(events=serializer.encode(events))",
                 "doc.models.flush_synced(lambda model: not serializer.has_ref(model))",
                 "msg = cls(header, metadata, patch_json)",
                 "msg.add_buffers(*serializer.buffers)"):
        if text not in source:
            raise InternalChanged(f"bokeh patch_doc.create no longer has {text!r}")
    sources = {name: inspect.getsource(getattr(Serializer, name))
               for name in ("__init__", "has_ref", "get_ref", "add_ref", "encode")}
    expected = {"__init__": "self._references = {id(obj): obj.ref for obj in references}",
                "has_ref": "return id(obj) in self._references",
                "get_ref": "return self._references.get(id(obj))",
                "add_ref": "self._references[id(obj)] = ref",
                "encode": "ref = self.get_ref(obj)"}
    for name, text in expected.items():
        if text not in sources[name]:
            raise InternalChanged(f"bokeh Serializer.{name} no longer has {text!r}")
    synced = inspect.getsource(DocumentModelManager.synced_references.fget)
    if "self._models.values() if model not in self._new_models" not in synced:
        raise InternalChanged("bokeh's synced references are no longer the document's models "
                              "not new since the last sync")
    from bokeh.model import Model

    if "return Ref(id=self._id)" not in inspect.getsource(Model.ref.fget):
        raise InternalChanged("bokeh Model.ref is no longer Ref(id=self._id)")
