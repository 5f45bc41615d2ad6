"""Temp folders of the Python system tests: removed when the tests that wrote them passed, kept
(and their paths printed) when one failed or with FORMATION_KEEP_FAULTS=1."""

import os
import shutil
import sys
import tempfile


class KeptOutput:
    """Mixin for a unittest.TestCase whose runs write into temp folders (`scratch_dir`): the
    folders are removed when the class is done and every test of it ran and passed, and kept
    (their paths printed) when one failed, when setUpClass failed (no test ran), or with
    FORMATION_KEEP_FAULTS=1 — as the Rust system tests' KeptDir does."""

    _scratch = None
    _ran = False
    _failed = False

    def run(self, result=None):
        n = len(result.failures) + len(result.errors) if result is not None else 0
        out = super().run(result)
        cls = type(self)
        cls._ran = True
        if out is not None and len(out.failures) + len(out.errors) > n:
            cls._failed = True
        return out


def scratch_dir(owner, prefix):
    """A new temp folder for a test's output, owned by `owner` (a KeptOutput TestCase or its class)."""
    cls = owner if isinstance(owner, type) else type(owner)
    d = tempfile.mkdtemp(prefix=prefix)
    if cls.__dict__.get("_scratch") is None:
        cls._scratch = []

        def done():
            if cls._ran and not cls._failed and os.environ.get("FORMATION_KEEP_FAULTS") != "1":
                for path in cls._scratch:
                    shutil.rmtree(path, ignore_errors=True)
            else:
                for path in cls._scratch:
                    print(f"output kept in {path}", file=sys.stderr)
        cls.addClassCleanup(done)
    cls._scratch.append(d)
    return d
