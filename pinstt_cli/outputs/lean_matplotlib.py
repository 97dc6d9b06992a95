"""matplotlib imported lean, in a process of pinstt's own that only draws off-screen
(:func:`arm`): without the docstrings of its artists' ``set()``, its fonts read from memory.

matplotlib writes, for every artist class it defines (``Artist.__init_subclass__``), a
signature and a docstring of its ``set()`` method listing every settable property, each
setter's docstring parsed for its accepted values (``matplotlib.artist.kwdoc``), and fills
``%(Line2D:kwdoc)s`` in other docstrings with the same text. That is about a third of importing
``matplotlib.figure`` (0.58 -> 0.42 s, medians of 6 imports on the 2-core machine), and on
``pinstt report``'s critical path: its drawer imports matplotlib before it draws. Only
``help()`` reads that text; drawing never does.

:func:`arm` imports nothing: it puts a finder first on ``sys.meta_path`` that, when this
process (or one it forks) first imports ``matplotlib.artist``, runs the module and then
replaces its ``kwdoc`` by one giving no text and ``Artist._update_set_signature_and_docstring``
by one setting only the flag ``__init_subclass__`` reads. The figures are the same bytes
(tests/test_lean_matplotlib.py). Nothing changes when matplotlib's artists are imported
already, or when a matplotlib lacks either name (it is imported as it is). The command line
arms it for ``report`` and ``run``; a program calling pinstt's API keeps matplotlib's
docstrings.

The same finder loads ``fontTools.agl`` (the Adobe glyph list, about 4 000 names made into
dictionaries when it runs) lazily (``importlib.util.LazyLoader``: the module runs when one
of its attributes is first read): matplotlib imports it for TeX's DVI files, read only with
``text.usetex``, so drawing off-screen never runs it (tested); with ``text.usetex`` set it
runs when first read, as it would have at import (0.015 s). Other modules were tried and are
run while drawing: ``matplotlib.widgets`` (each canvas makes a ``widgets.LockDraw``) and
``matplotlib.dviread`` (imported again by name, which reads its ``__spec__`` on Python 3.11).

And it reads the fonts matplotlib draws with from memory (:func:`fonts_in_memory`):
matplotlib gives FreeType a font file as a Python file object, which FreeType reads by seeks
and a read at every glyph it loads, each a system call of a buffered file (the demo's report:
17 200 reads and 33 300 seeks in all its processes, 2 200 and 2 000 with the fonts in memory,
the imports'). ``font_manager._get_font`` (the cache of open fonts) is made again around an
``ft2font`` whose ``FT2Font`` is given the file's bytes (``io.BytesIO``, each file read once a
process) instead of its path: the same glyphs, no system call per glyph (0.75 against 0.79 s of
the demo's report, 1.23 against 1.32 s of CPU, 20 alternations). matplotlib empties its own
cache in a forked child (its fonts would share one FreeType library with the parent's, its
comment says, and a file object shares its file offset with the parent's); a font read from
memory shares nothing with the parent once forked (each process has its own copy of the
library's memory), so this cache is kept across a fork and a forked figure worker draws with
its parent's open fonts (pinstt forks only while no other thread of the process is inside
FreeType: the drawer's threads start after its worker is forked). A font opened this way names
no file (``FT2Font.fname`` is its ``BytesIO``): matplotlib's PDF and PostScript writers, which
embed the font from its file, would fail in such a process; pinstt draws PNGs with Agg only.
"""

from __future__ import annotations

import io
import os
import sys
import types
from typing import Any

_UPDATE = "_update_set_signature_and_docstring"
ARTIST = "matplotlib.artist"
FONTS = "matplotlib.font_manager"
LAZY = ("fontTools.agl",)  # run when first read


def arm() -> bool:
    """Make this process's first import of matplotlib lean (see the module). False when it is
    too late (``matplotlib.artist`` imported) or armed already."""
    if ARTIST in sys.modules or any(isinstance(f, _Finder) for f in sys.meta_path):
        return False
    sys.meta_path.insert(0, _Finder({ARTIST, FONTS, *LAZY} - set(sys.modules)))
    return True


def lean(artist: Any) -> bool:
    """Patch the module ``matplotlib.artist`` just run (see the module); False when a name is
    missing (another matplotlib)."""
    base = getattr(artist, "Artist", None)
    if not callable(getattr(artist, "kwdoc", None)) or not hasattr(base, _UPDATE):
        return False
    artist.kwdoc = _no_property_text
    setattr(base, _UPDATE, classmethod(_flag_only))
    return True


def _no_property_text(artist: Any) -> str:
    """``matplotlib.artist.kwdoc`` made lean: no text."""
    return ""


def _flag_only(cls: Any) -> None:
    """``Artist._update_set_signature_and_docstring`` made lean: only the flag that tells a
    subclass its ``set`` is matplotlib's generated one (``Artist.__init_subclass__`` reads it),
    without the signature and the docstring."""
    cls.set._autogenerated_signature = True


def fonts_in_memory(font_manager: Any) -> bool:
    """Make the module ``matplotlib.font_manager`` just run open its fonts from memory (see
    the module): its ``_get_font`` made again from the same code, seeing an ``ft2font`` whose
    ``FT2Font`` reads the file into memory first, in a cache of the same size. False when a
    name is missing (another matplotlib): left as it is."""
    import functools

    cached = getattr(font_manager, "_get_font", None)
    opener = getattr(cached, "__wrapped__", None)
    ft2font = getattr(font_manager, "ft2font", None)
    if not isinstance(opener, types.FunctionType) or not hasattr(ft2font, "FT2Font"):
        return False
    parameters = getattr(cached, "cache_parameters", dict)()
    names = {**vars(font_manager), "ft2font": _FromMemory(ft2font)}  # only _get_font sees it
    again = types.FunctionType(opener.__code__, names, opener.__name__, opener.__defaults__,
                               opener.__closure__)  # fmt: skip
    again.__kwdefaults__ = opener.__kwdefaults__
    functools.update_wrapper(again, opener)
    font_manager._get_font = functools.lru_cache(parameters.get("maxsize", 64))(again)
    return True


class _FromMemory:
    """matplotlib's ``ft2font`` module as the remade ``_get_font`` sees it: ``FT2Font`` opens a
    font given by its path from the file's bytes, each file read once (its fonts of several
    cache entries, e.g. the fallback font of each, share one bytes object: a ``BytesIO`` does
    not copy the bytes it is given); every other name is the module's."""

    def __init__(self, module: Any) -> None:
        self._module = module
        self._files: dict[str, bytes] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._module, name)

    def FT2Font(self, font: Any, *args: Any, **kwargs: Any) -> Any:  # noqa: N802 - its name
        if isinstance(font, (str, bytes, os.PathLike)):
            path = os.fsdecode(font)
            data = self._files.get(path)
            if data is None:
                with open(path, "rb") as f:
                    data = self._files[path] = f.read()
            font = io.BytesIO(data)
        return self._module.FT2Font(font, *args, **kwargs)


class _Finder:
    """Finds ``matplotlib.artist``, ``matplotlib.font_manager`` and the :data:`LAZY` modules
    by the other finders, the first two's loaders wrapped so that :func:`lean` and
    :func:`fonts_in_memory` run right after each module, the others in a ``LazyLoader``;
    leaves ``sys.meta_path`` once each has been found."""

    def __init__(self, names: set[str]) -> None:
        self.names = names

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name not in self.names:
            return None
        import importlib.util

        self.names.discard(name)
        sys.meta_path[:] = [f for f in sys.meta_path if f is not self]
        try:
            spec = importlib.util.find_spec(name)
        finally:
            if self.names:
                sys.meta_path.insert(0, self)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        then = {ARTIST: lean, FONTS: fonts_in_memory}.get(name)
        loader = spec.loader
        spec.loader = _Then(loader, then) if then else importlib.util.LazyLoader(loader)
        return spec


class _Then:
    """A loader that runs ``inner``'s module, then ``then`` on it."""

    def __init__(self, inner: Any, then: Any) -> None:
        self.inner, self.then = inner, then

    def create_module(self, spec: Any) -> Any:
        return self.inner.create_module(spec)

    def exec_module(self, module: Any) -> None:
        self.inner.exec_module(module)
        self.then(module)
