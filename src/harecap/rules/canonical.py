"""Canonical keys of leaf tasks and actions: word order kept, object ids replaced by type slots.

The id syntax comes from the environment (:class:`harecap.core.IdSyntax`), so the same code
serves every env and no action class needs a hand-written rule. All functions here are pure.

Normalisation, in order: Unicode NFKC, lower case, curly quotes to ``'``, runs of whitespace to one
space; then each id match is replaced by its placeholder; then every character other than a letter,
digit, ``_``, ``#``, an apostrophe inside a word (``pot#'s``) or a slash between words (``in/on``)
becomes a space, and spaces are collapsed.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Mapping
from typing import NamedTuple

from harecap.core import IdSyntax
from harecap.errors import ConfigError

_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u02bc": "'", "`": "'"})
_OTHER = re.compile(r"[^\w#'/\s]+")
_LONE_APOSTROPHE = re.compile(r"(?<![\w#])'|'(?![\w#])")
_LONE_SLASH = re.compile(r"(?<![\w#])/|/(?![\w#])")
_WORD = re.compile(r"\w+")
_UNUSUAL = re.compile(r"[^a-z0-9#_ ]|  ")
"""A character that :func:`_clean` may change (the common case has none)."""


class Canonical(NamedTuple):
    """A text's canonical key and the ids it mentions, each occurrence in order (repeats kept)."""

    key: str
    """The canonical text, e.g. ``"pick up bread# from table# using robot#"``."""
    occurrences: tuple[str, ...]
    """The id of each placeholder in ``key``, left to right, e.g. ``("bread1", "table2", ...)``."""

    @property
    def ids(self) -> tuple[str, ...]:
        """The distinct ids, in order of first mention."""
        return tuple(dict.fromkeys(self.occurrences))


class IdMatcher:
    """A compiled :class:`~harecap.core.IdSyntax`; build once, use for many texts.

    With ``typed=False`` every id becomes a bare ``#`` (``pick up # from # using #``), so a key
    no longer names the object types (a library setting, ``typed_ids``).

    Raises:
        ConfigError: the pattern is not a valid regex, or ``type_group`` is not one of its groups.
    """

    def __init__(self, syntax: IdSyntax, *, typed: bool = True) -> None:
        try:
            self.regex = re.compile(syntax.pattern)
        except re.error as e:
            raise ConfigError(f"id pattern {syntax.pattern!r} is not a valid regex: {e}") from None
        if not 1 <= syntax.type_group <= self.regex.groups:
            raise ConfigError(
                f"id pattern {syntax.pattern!r} has {self.regex.groups} group(s); type_group "
                f"{syntax.type_group} must name the group holding the type name"
            )
        self.syntax = syntax
        self.typed = typed
        self._others = tuple(g for g in range(1, self.regex.groups + 1) if g != syntax.type_group)

    def scan(self, text: str) -> Canonical:
        """Canonical key and id occurrences of ``text`` (see :func:`canonical_leaf_text`)."""
        normal = " ".join(unicodedata.normalize("NFKC", text).lower().translate(_QUOTES).split())
        parts: list[str] = []
        occurrences: list[str] = []
        position = 0
        for match in self.regex.finditer(normal):
            if match.end() == match.start():
                continue
            parts.append(normal[position : match.start()])
            parts.append(self._placeholder(match))
            occurrences.append(match.group(0))
            position = match.end()
        parts.append(normal[position:])
        return Canonical(_clean("".join(parts)), tuple(occurrences))

    def type_of(self, object_id: str) -> str | None:
        """The type name of an id (``"bread12"`` -> ``"bread"``); ``None`` if it is not an id."""
        match = self.regex.fullmatch(object_id)
        return None if match is None else match.group(self.syntax.type_group)

    def referents(self, *actions: Canonical, unique: bool = False) -> dict[str, str]:
        """Type name -> an id of that type mentioned in ``actions`` (the first one).

        With ``unique``, only the types with exactly one distinct id in ``actions``: there a
        type word names one object without doubt.
        """
        found: dict[str, list[str]] = {}
        for action in actions:
            for object_id in action.ids:
                kind = self.type_of(object_id)
                if kind and object_id not in found.setdefault(kind, []):
                    found[kind].append(object_id)
        return {k: v[0] for k, v in found.items() if not unique or len(v) == 1}

    def scan_type_words(self, text: str, referents: Mapping[str, str]) -> Canonical:
        r"""The canonical form of an id-free text in which type words stand for ids.

        Each whole word equal to a type name in ``referents`` becomes the placeholder an id of
        that type gets (``grab the cheese`` -> ``grab the cheese#``, untyped ``grab the #``), and
        its occurrence is ``referents[word]``. A text that mentions an id is scanned as usual.

        >>> m = IdMatcher(IdSyntax(pattern=r"\b([a-z]+)(\d+)\b"), typed=False)
        >>> m.scan_type_words("Grab the cheese", {"cheese": "cheese1", "table": "table2"})
        Canonical(key='grab the #', occurrences=('cheese1',))
        """
        normal = " ".join(unicodedata.normalize("NFKC", text).lower().translate(_QUOTES).split())
        if any(m.end() > m.start() for m in self.regex.finditer(normal)):
            return self.scan(text)
        parts: list[str] = []
        occurrences: list[str] = []
        position = 0
        for word in _WORD.finditer(normal):
            object_id = referents.get(word.group(0))
            if object_id is None:
                continue
            match = self.regex.fullmatch(object_id)
            if match is None:
                continue
            parts.append(normal[position : word.start()])
            parts.append(self._placeholder(match))
            occurrences.append(object_id)
            position = word.end()
        parts.append(normal[position:])
        return Canonical(_clean("".join(parts)), tuple(occurrences))

    def _placeholder(self, match: re.Match[str]) -> str:
        """The match with every group but the type group replaced by ``#`` (untyped: ``#``)."""
        if not self.typed:
            return "#"
        start = match.start()
        text = match.group(0)
        if not self._others:
            return text[: match.end(self.syntax.type_group) - start] + "#"
        out: list[str] = []
        cursor = 0
        for group in self._others:
            begin, end = match.span(group)
            if begin < 0 or begin - start < cursor:
                continue
            out.append(text[cursor : begin - start])
            out.append("#")
            cursor = end - start
        out.append(text[cursor:])
        return "".join(out)


def _clean(text: str) -> str:
    if not _UNUSUAL.search(text):
        return text.strip()
    text = _OTHER.sub(" ", text)
    text = _LONE_APOSTROPHE.sub(" ", text)
    text = _LONE_SLASH.sub(" ", text)
    return " ".join(text.split())


def canonical_leaf_text(text: str, ids: IdSyntax) -> str:
    r"""The canonical key of a leaf task or action: ids become type placeholders.

    Word order is kept; case, spacing and punctuation are normalised.

    Args:
        text: A leaf task or an action string.
        ids: The environment's id syntax.

    Returns:
        The key; ``""`` when nothing but punctuation and spaces is left.

    >>> RT = IdSyntax(pattern=r"\b([a-z]+)(\d+)\b")
    >>> canonical_leaf_text("Pick up Bread12 from table2 using robot1.", RT)
    'pick up bread# from table# using robot#'
    >>> canonical_leaf_text("Boil pot1's contents on stove1", RT)
    "boil pot#'s contents on stove#"
    >>> canonical_leaf_text("  Do   nothing ", RT)
    'do nothing'
    >>> canonical_leaf_text("'Cut lettuce1', then wait!", RT)
    'cut lettuce# then wait'
    >>> canonical_leaf_text("...", RT)
    ''
    >>> AW = IdSyntax(pattern=r"\b([a-z]+) (\d+)\b")
    >>> canonical_leaf_text("put apple 1 in/on countertop 1", AW)
    'put apple # in/on countertop #'
    >>> canonical_leaf_text("Go to  Cabinet 12", AW)
    'go to cabinet #'
    """
    return IdMatcher(ids).scan(text).key


def ids(text: str, syntax: IdSyntax) -> tuple[str, ...]:
    r"""The distinct object ids in ``text``, lower-cased, in order of first mention.

    Use ``set(ids(...))`` for the paper's set operations (``ids(task) <= ids(action)``).

    >>> ids("Stack patty1 on top of Patty2 using robot1 (patty1 again)",
    ...     IdSyntax(pattern=r"\b([a-z]+)(\d+)\b"))
    ('patty1', 'patty2', 'robot1')
    >>> ids("take apple 1 from countertop 2", IdSyntax(pattern=r"\b([a-z]+) (\d+)\b"))
    ('apple 1', 'countertop 2')
    >>> ids("Do nothing", IdSyntax(pattern=r"\b([a-z]+)(\d+)\b"))
    ()
    """
    return IdMatcher(syntax).scan(text).ids
