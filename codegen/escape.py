"""Escaping of free text for every language a generated file is written in.

Text from a robot description (its description, names, units, parameter docs, the
source path) reaches generated Python docstrings, C comments, C string literals,
JSON and Markdown. Each function here turns arbitrary text (any unicode, NUL, lone
surrogates, quotes, backslashes, newlines) into text that, pasted at its place in
the file, is inert: it cannot end the docstring, comment or string, cannot splice
lines, and shows the original readably. Every template gets them as filters
(:mod:`codegen.templating`): ``pydoc``, ``pystr``, ``ccomment``, ``cstr``, ``md``.
"""

from __future__ import annotations

import json
import unicodedata

#: Unicode categories written as escapes everywhere: controls, format characters
#: (bidirectional overrides), surrogates, unassigned, private use, line/paragraph separators.
_INVISIBLE = {"Cc", "Cf", "Cs", "Cn", "Co", "Zl", "Zp"}
_NAMED = {"\n": "\\n", "\t": "\\t", "\r": "\\r"}


def _visible(ch: str) -> bool:
    return unicodedata.category(ch) not in _INVISIBLE


def _escape_code(ch: str) -> str:
    """A Python-style escape of one character: \\n, \\xNN, \\uNNNN or \\UNNNNNNNN."""
    if ch in _NAMED:
        return _NAMED[ch]
    code = ord(ch)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


def python_docstring(text: str) -> str:
    """``text`` as the inside of a ``\"\"\"...\"\"\"`` (non-raw) docstring, same value.

    Backslashes and double quotes are escaped (so ``\"\"\"`` cannot close it, and a
    trailing quote cannot merge with the closing ones); invisible characters become
    escapes; newlines stay newlines (a docstring may span lines).
    """
    out = []
    for ch in str(text):
        if ch == "\\":
            out.append("\\\\")
        elif ch == '"':
            out.append('\\"')
        elif ch == "\n":
            out.append("\n")
        elif _visible(ch):
            out.append(ch)
        else:
            out.append(_escape_code(ch))
    return "".join(out)


def python_string(text: str) -> str:
    """A Python string literal of ``text`` (quotes included), ASCII-safe for any input."""
    return "".join(ch if _visible(ch) and ch.isascii() else _escape_code(ch)
                   for ch in repr(str(text)))


def c_comment(text: str) -> str:
    """``text`` on one line, safe inside ``/* ... */``.

    Newlines and invisible characters become visible escapes (``\\n``, ``\\x00``), so
    the text stays on its line and no backslash can end a line (no line splicing);
    ``*/``, ``/*`` and ``??`` (trigraphs, which gcc honours in ISO C modes) are broken
    with a backslash: ``*\\/``, ``/\\*``, ``?\\?``. A backslash is written ``\\\\`` (``\\x5c``
    at the very end, where it would splice the line with the next).
    """
    out = []
    for ch in str(text):
        if ch == "\\":
            out.append("\\\\")
        elif not _visible(ch):
            out.append(_escape_code(ch))
        elif ch == "/" and out and out[-1].endswith("*"):
            out.append("\\/")
        elif ch == "*" and out and out[-1].endswith("/"):
            out.append("\\*")
        elif ch == "?" and out and out[-1].endswith("?"):
            out.append("\\?")
        else:
            out.append(ch)
    if out and out[-1] == "\\\\":
        out[-1] = "\\x5c"  # a last backslash would splice the line with the next
    return "".join(out)


def c_string(text: str) -> str:
    """The inside of a C string literal (quotes not included) with the value ``text``.

    ASCII only: non-ASCII text is written as octal escapes of its UTF-8 bytes (lone
    surrogates as ``\\udcxx`` text); ``\\``, ``"`` and ``?`` (trigraphs) are escaped.
    Octal escapes always have three digits, so a following digit cannot extend them.
    """
    out = []
    for byte in str(text).encode("utf-8", errors="backslashreplace"):
        ch = chr(byte)
        if ch in '\\"?':
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("\\n")
        elif 0x20 <= byte < 0x7F:
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return "".join(out)


def json_string(text: str) -> str:
    """A JSON string literal of ``text`` (quotes included), ASCII only."""
    return json.dumps(str(text), ensure_ascii=True)


def toml_string(text: str) -> str:
    """A TOML basic string of ``text`` (quotes included), ASCII only: backslash, quote,
    control and non-ASCII characters as \\uXXXX or \\UXXXXXXXX (TOML has no \\x)."""
    def one(ch: str) -> str:
        if ch in '"\\':
            return "\\" + ch
        if ch.isascii() and ch.isprintable():
            return ch
        code = ord(ch)
        return f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"
    return '"' + "".join(one(ch) for ch in str(text)) + '"'


def toml_comment(text: str) -> str:
    """``text`` for one ``#`` comment line: its line breaks and other invisible or
    non-ASCII characters escaped, so it cannot end the comment."""
    return toml_string(text)[1:-1]


_MARKDOWN_SPECIAL = set("\\`*_{}[]()<>#+-.!|~&")


def markdown(text: str) -> str:
    """``text`` as one line of literal Markdown: no markup, no HTML, no line break.

    Markdown and HTML metacharacters get a backslash (CommonMark's escapes);
    invisible characters, newlines included, become visible escapes.
    """
    out = []
    for ch in str(text):
        if ch in _MARKDOWN_SPECIAL:
            out.append("\\" + ch)
        elif not _visible(ch):
            out.append(_escape_code(ch).replace("\\", "\\\\"))
        else:
            out.append(ch)
    return "".join(out)


#: The Jinja filters, by name.
FILTERS = {
    "pydoc": python_docstring,
    "pystr": python_string,
    "ccomment": c_comment,
    "cstr": c_string,
    "json": json_string,
    "md": markdown,
}

#: The filters of each language a backend writes (:attr:`Backend.languages
#: <codegen.emit.backends.protocol.Backend.languages>`): its comments and strings.
LANGUAGES = {"c": ("ccomment", "cstr"), "python": ("pydoc", "pystr")}
