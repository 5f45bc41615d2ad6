"""Load a YAML file: with PyYAML when it is installed (any ROS 2 machine has it), else with a
small reader for the subset the formation's config files use, so that the Cyclone DDS venv needs
no extra package.

The subset: block mappings and sequences (``key: value``, ``- item``, ``- key: value``), flow
collections (``[0, 5, "pi/4"]``, ``{ id: 1, x: -4 }``, possibly over several lines), quoted and
plain scalars (int, float, true/false, null/~, strings), ``#`` comments. Anything else (anchors,
tags, block scalars ``|``/``>``, several documents) is an error that says to install PyYAML.
"""

import re

__all__ = ["load", "loads", "YamlError"]


class YamlError(ValueError):
    pass


def load(path, force_builtin=False):
    with open(path, encoding="utf-8") as f:
        return loads(f.read(), force_builtin=force_builtin, name=str(path))


def loads(text, force_builtin=False, name="<string>"):
    if not force_builtin:
        try:
            import yaml
        except ImportError:
            pass
        else:
            try:
                return yaml.safe_load(text)
            except yaml.YAMLError as e:
                raise YamlError(f"{name}: {e}") from None
    return _Reader(text, name).document()


_INT = re.compile(r"^[-+]?(0|[1-9][0-9_]*)$")
_FLOAT = re.compile(r"^[-+]?(\.[0-9]+|[0-9][0-9_]*(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")


def _plain(tok):
    t = tok.strip()
    if t in ("", "~", "null", "Null", "NULL"):
        return None
    if t in ("true", "True", "TRUE"):
        return True
    if t in ("false", "False", "FALSE"):
        return False
    if _INT.match(t):
        return int(t.replace("_", ""))
    if _FLOAT.match(t):
        return float(t.replace("_", ""))
    low = t.lower()
    if low in (".inf", "+.inf"):
        return float("inf")
    if low == "-.inf":
        return float("-inf")
    if low == ".nan":
        return float("nan")
    return t


def _strip_comment(line):
    """Drop a # comment (at line start or after whitespace, outside quotes)."""
    q = None
    for i, c in enumerate(line):
        if q:
            if c == q:
                q = None
        elif c in "'\"":
            q = c
        elif c == "#" and (i == 0 or line[i - 1] in " \t"):
            return line[:i].rstrip()
    return line.rstrip()


def _balance(s):
    """Open brackets minus closed ones, outside quotes."""
    n, q = 0, None
    for c in s:
        if q:
            if c == q:
                q = None
        elif c in "'\"":
            q = c
        elif c in "[{":
            n += 1
        elif c in "]}":
            n -= 1
    return n


def _split_key(s):
    """'key: rest' -> (key, rest) when s is a mapping entry (': ' or a trailing ':' outside
    quotes and brackets); else None."""
    q, depth = None, 0
    for i, c in enumerate(s):
        if q:
            if c == q:
                q = None
        elif c in "'\"":
            q = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == ":" and depth == 0 and (i + 1 == len(s) or s[i + 1] in " \t"):
            key = s[:i].strip()
            if len(key) >= 2 and key[0] == key[-1] and key[0] in "'\"":
                key = key[1:-1]
            else:
                key = _plain(key)
            return key, s[i + 1:].strip()
    return None


class _Flow:
    """Parser of one flow value: [..], {..}, quoted or plain scalar."""

    def __init__(self, text, err):
        self.s, self.i, self.err = text, 0, err

    def ws(self):
        while self.i < len(self.s) and self.s[self.i] in " \t\r\n":
            self.i += 1

    def value(self, in_flow=False):
        self.ws()
        if self.i >= len(self.s):
            return None
        c = self.s[self.i]
        if c == "[":
            self.i += 1
            out = []
            while True:
                self.ws()
                if self.peek("]"):
                    self.i += 1
                    return out
                out.append(self.value(True))
                self.ws()
                if self.peek(","):
                    self.i += 1
                elif not self.peek("]"):
                    raise self.err(f"expected ',' or ']' in {self.s!r}")
        if c == "{":
            self.i += 1
            out = {}
            while True:
                self.ws()
                if self.peek("}"):
                    self.i += 1
                    return out
                k = self.value(True)
                self.ws()
                if not self.peek(":"):
                    raise self.err(f"expected ':' in {self.s!r}")
                self.i += 1
                out[k] = self.value(True)
                self.ws()
                if self.peek(","):
                    self.i += 1
                elif not self.peek("}"):
                    raise self.err(f"expected ',' or '}}' in {self.s!r}")
        if c in "'\"":
            return self.quoted(c)
        if c in "&*!|>%@`":
            raise self.err(f"YAML feature {c!r} not supported without PyYAML (pip install PyYAML)")
        j = self.i
        while j < len(self.s):
            ch = self.s[j]
            if in_flow and ch in ",]}":
                break
            if in_flow and ch == ":" and (j + 1 == len(self.s) or self.s[j + 1] in " \t,]}"):
                break
            j += 1
        tok, self.i = self.s[self.i:j], j
        return _plain(tok)

    def quoted(self, q):
        self.i += 1
        out = []
        while self.i < len(self.s):
            c = self.s[self.i]
            if q == "'" and c == "'":
                if self.s[self.i + 1:self.i + 2] == "'":
                    out.append("'")
                    self.i += 2
                    continue
                self.i += 1
                return "".join(out)
            if q == '"' and c == "\\":
                nxt = self.s[self.i + 1:self.i + 2]
                out.append({"n": "\n", "t": "\t", '"': '"', "\\": "\\", "/": "/"}.get(nxt, "\\" + nxt))
                self.i += 2
                continue
            if c == q:
                self.i += 1
                return "".join(out)
            out.append(c)
            self.i += 1
        raise self.err(f"unterminated string in {self.s!r}")

    def peek(self, c):
        return self.i < len(self.s) and self.s[self.i] == c


class _Reader:
    def __init__(self, text, name):
        self.name = name
        self.lines = []  # (lineno, indent, content)
        for n, raw in enumerate(text.splitlines(), 1):
            if "\t" in raw[:len(raw) - len(raw.lstrip())]:
                raise self.err(f"line {n}: tab in indentation")
            line = _strip_comment(raw)
            if not line.strip():
                continue
            s = line.strip()
            if s in ("---", "...") and not self.lines:
                continue
            if s in ("---", "..."):
                raise self.err(f"line {n}: several YAML documents are not supported without PyYAML")
            self.lines.append([n, len(line) - len(line.lstrip()), s])
        self.i = 0

    def err(self, msg):
        return YamlError(f"{self.name}: {msg}")

    def document(self):
        if not self.lines:
            return None
        v = self.block(self.lines[0][1])
        if self.i < len(self.lines):
            raise self.err(f"line {self.lines[self.i][0]}: unexpected indentation")
        return v

    def flow(self, text):
        """A flow value starting in `text` on the current line; joins the next lines while
        brackets are open. Consumes the lines used."""
        n = self.lines[self.i][0]
        self.i += 1
        while _balance(text) > 0 and self.i < len(self.lines):
            text += " " + self.lines[self.i][2]
            self.i += 1
        p = _Flow(text, lambda m: self.err(f"line {n}: {m}"))
        v = p.value()
        p.ws()
        if p.i != len(p.s):
            raise self.err(f"line {n}: unexpected {p.s[p.i:]!r}")
        return v

    def block(self, indent):
        n, ind, s = self.lines[self.i]
        if s == "-" or s.startswith("- "):
            return self.sequence(ind)
        if _split_key(s) is not None:
            return self.mapping(ind)
        return self.flow(s)

    def value_after(self, rest, indent, allow_same_indent_seq):
        """The value of 'key:' / '-' whose inline text is `rest`."""
        if rest:
            if rest[0] in "|>":
                raise self.err(f"line {self.lines[self.i][0]}: block scalars need PyYAML (pip install PyYAML)")
            return self.flow(rest)
        self.i += 1
        if self.i < len(self.lines):
            ind = self.lines[self.i][1]
            s = self.lines[self.i][2]
            if ind > indent or (allow_same_indent_seq and ind == indent and (s == "-" or s.startswith("- "))):
                return self.block(ind)
        return None

    def mapping(self, indent):
        out = {}
        while self.i < len(self.lines):
            n, ind, s = self.lines[self.i]
            if ind < indent:
                break
            if ind > indent:
                raise self.err(f"line {n}: unexpected indentation")
            kv = _split_key(s)
            if kv is None:
                raise self.err(f"line {n}: expected 'key: value', got {s!r}")
            k, rest = kv
            if k in out:
                raise self.err(f"line {n}: duplicate key {k!r}")
            out[k] = self.value_after(rest, indent, True)
        return out

    def sequence(self, indent):
        out = []
        while self.i < len(self.lines):
            n, ind, s = self.lines[self.i]
            if ind < indent or not (s == "-" or s.startswith("- ")):
                if ind > indent:
                    raise self.err(f"line {n}: unexpected indentation")
                break
            if ind > indent:
                raise self.err(f"line {n}: unexpected indentation")
            rest = s[1:].lstrip()
            col = ind + (len(s) - len(rest))
            if rest and _split_key(rest) is not None and rest[0] not in "[{'\"":
                # "- key: value" starts a mapping at the column of "key".
                self.lines[self.i] = [n, col, rest]
                out.append(self.mapping(col))
            elif rest.startswith("- "):
                self.lines[self.i] = [n, col, rest]
                out.append(self.sequence(col))
            else:
                out.append(self.value_after(rest, ind, False))
        return out
