#!/usr/bin/env python3
"""Counts of issue 22's shape rules over the Rust sources (outside tests, benches and generated
code): functions longer than 80 lines, main.rs files longer than 200 lines, and non-test
signatures returning `Result<_, String>`.

    python3 tools/shape_counts.py [ROOT] [--list] [--check]

With --check (the test command's gate) it exits 1 when any count is not zero, listing what broke
the rule.

A function's length runs from its `fn` line to its closing brace (brace matching on the source
with strings, chars and comments skipped); `#[cfg(test)]` modules are left out.
"""
import os
import re
import sys

SKIP_DIRS = {"target", ".git", ".venv", ".ros", "tests", "benches", "out"}


def strip(src):
    """Source with comments, strings and char literals blanked (newlines kept)."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif src.startswith("/*", i):
            j = src.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", src[i:j]))
            i = j
        elif c == "r" and re.match(r'r#*"', src[i:i + 10]):
            m = re.match(r'r(#*)"', src[i:])
            end = '"' + m.group(1)
            j = src.find(end, i + len(m.group(0)))
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", src[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and src[j] != '"':
                j += 2 if src[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", src[i:j + 1]))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", src[i:i + 4]):
            m = re.match(r"'(\\.|[^\\'])'", src[i:])
            out.append(" " * len(m.group(0)))
            i += len(m.group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


def test_module_spans(code):
    spans = []
    for m in re.finditer(r"#\[cfg\(test\)\]\s*(pub\s+)?mod\s+\w+\s*\{", code):
        spans.append((m.start(), match_brace(code, m.end() - 1)))
    return spans


def match_brace(code, open_at):
    depth = 0
    for j in range(open_at, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def scan(path):
    src = open(path, encoding="utf-8").read()
    code = strip(src)
    tests = test_module_spans(code)
    in_test = lambda pos: any(a <= pos <= b for a, b in tests)  # noqa: E731
    long_fns, string_errs = [], []
    for m in re.finditer(r"\bfn\s+(\w+)", code):
        if in_test(m.start()):
            continue
        # the signature runs to the body's `{` or a `;` (trait method without body)
        k = m.end()
        depth = 0
        while k < len(code):
            ch = code[k]
            if ch in "(<[":
                depth += 1
            elif ch in ")>]":
                depth -= 1
            elif ch in "{;" and depth <= 0:
                break
            k += 1
        sig = src[m.start():k]
        line = code.count("\n", 0, m.start()) + 1
        if re.search(r"Result<[^;{]*,\s*String\s*>", sig):
            string_errs.append((path, line, m.group(1)))
        if k < len(code) and code[k] == "{":
            end = match_brace(code, k)
            length = code.count("\n", m.start(), end) + 1
            if length > 80:
                long_fns.append((path, line, m.group(1), length))
    return long_fns, string_errs, src.count("\n")


def main(argv):
    root = next((a for a in argv if not a.startswith("--")), ".")
    check = "--check" in argv
    listing = "--list" in argv or check
    long_fns, string_errs, long_mains = [], [], []
    for d, dirs, files in os.walk(root):
        dirs[:] = [x for x in dirs if x not in SKIP_DIRS]
        for f in files:
            if not f.endswith(".rs") or f == "tests.rs" or f == "build.rs":
                continue
            p = os.path.relpath(os.path.join(d, f), root)
            lf, se, lines = scan(os.path.join(d, f))
            long_fns += [(p,) + x[1:] for x in lf]
            string_errs += [(p,) + x[1:] for x in se]
            if f == "main.rs" and lines > 200:
                long_mains.append((p, lines))
    print(f"functions over 80 lines: {len(long_fns)}")
    if listing:
        for p, line, name, n in sorted(long_fns, key=lambda x: -x[3]):
            print(f"  {p}:{line} {name} ({n} lines)")
    print(f"main.rs over 200 lines: {len(long_mains)}")
    if listing:
        for p, n in long_mains:
            print(f"  {p} ({n} lines)")
    print(f"non-test signatures returning Result<_, String>: {len(string_errs)}")
    if listing:
        for p, line, name in string_errs:
            print(f"  {p}:{line} {name}")
    return 1 if check and (long_fns or long_mains or string_errs) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
