"""Sphinx configuration of the API reference (docs/api): autodoc + numpydoc, built by tests/test_api_docs.py.

Only the API is built with Sphinx; the guide and the design notes stay Markdown in docs/.  Every public
object is documented once, where users reach it: the names of ``hdmesh.__all__`` on the ``hdmesh`` page,
each subpackage's other ``__all__`` names on its own page (``autodoc-skip-member`` below drops the
re-exports, which would otherwise be described twice).

References (``:func:`name```) are checked: ``nitpicky`` makes an unresolved one a warning and the test
builds with ``-W``.  :func:`_resolve` first finds the object a reference names (relative to the module
and class it is written in, as Python would) and links it to where that same object is documented (a
re-export, a short name); a reference to an object that exists but is not part of the reference (an
internal module such as ``hdmesh.io.models``, ``numpy.gradient``) is shown as code without a link.  A
reference that names nothing (a typo, a renamed or removed function) stays a warning: the build fails.
"""

import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "src")))

project = "hdmesh"
author = "hdmesh developers"
extensions = ["sphinx.ext.autodoc", "numpydoc"]
master_doc = "index"
exclude_patterns = ["_build"]
html_theme = "alabaster"
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"       # the numpydoc Parameters sections say the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
nitpicky = True                  # a reference to something not documented is a warning (-W: an error)

_MISSING = object()
_DOCUMENTED = {}  # id(object) -> its documented full name (filled once, when references are resolved)


def _lookup(name: str):
    """The object that the dotted ``name`` names (a module, then attributes), or _MISSING."""
    import importlib

    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        except Exception:  # noqa: BLE001 - a module that fails to import names nothing here
            return _MISSING
        for attr in parts[cut:]:
            obj = getattr(obj, attr, _MISSING)
            if obj is _MISSING:
                return _MISSING
        return obj
    return _MISSING


def _documented(env) -> dict:
    if not _DOCUMENTED:
        for full in env.get_domain("py").objects:
            obj = _lookup(full)
            if obj is not _MISSING and (callable(obj) or isinstance(obj, property) or hasattr(obj, "__path__")):
                _DOCUMENTED.setdefault(id(obj), full)
    return _DOCUMENTED


def _is_field(cls, name: str) -> bool:
    return cls is not _MISSING and (name in getattr(cls, "__dataclass_fields__", {})
                                    or name in getattr(cls, "__annotations__", {}))


def _short_name_homes(target: str) -> list:
    """Where a bare name (``decode_stream``, as a docstring of hdmesh.codec.decoder says it) is defined: the
    one hdmesh module that defines an object of that name, if there is exactly one."""
    import sys

    if "." in target:
        return []
    homes = {id(obj): f"{m}.{target}" for m, mod in list(sys.modules.items())
             if m.startswith("hdmesh") and mod is not None
             for obj in [getattr(mod, target, None)]
             if obj is not None and getattr(obj, "__module__", None) == m}
    return list(homes.values()) if len(homes) == 1 else []


def _resolve(app, env, node, contnode):
    """missing-reference: link a reference to where its object is documented; see the module docstring."""
    if node.get("refdomain") != "py":
        return None
    target, mod, cls = node["reftarget"], node.get("py:module"), node.get("py:class")
    candidates = ([f"{mod}.{cls}.{target}"] if mod and cls else []) + ([f"{mod}.{target}"] if mod else []) + [target]
    for name in candidates + _short_name_homes(target):
        obj = _lookup(name)
        if obj is _MISSING:
            if cls and name.startswith(f"{mod}.{cls}.") and _is_field(_lookup(f"{mod}.{cls}"), target):
                return contnode  # a dataclass field or an annotated attribute of the class
            continue
        full = _documented(env).get(id(obj))
        if full is not None and full != name:
            ref = env.get_domain("py").resolve_xref(env, node["refdoc"], app.builder, node["reftype"], full, node,
                                                    contnode)
            if ref is not None:
                return ref
        return contnode  # it exists, but is not part of the reference: plain code
    return None


def _skip_reexports(app, what, name, obj, skip, options):
    """A subpackage's member that hdmesh itself exports is documented on the hdmesh page only."""
    import hdmesh

    mod = getattr(app.env, "temp_data", {}).get("autodoc:module")
    if mod and mod != "hdmesh" and name in hdmesh.__all__ and getattr(hdmesh, name) is obj:
        return True
    return skip


def setup(app):
    app.connect("autodoc-skip-member", _skip_reexports)
    app.connect("missing-reference", _resolve)
