"""Exit 0 when every `name==version` line of the given requirements files is installed at that
version in this interpreter's environment (no network), else 1 (and name what is missing)."""
import re
import sys
from importlib.metadata import PackageNotFoundError, version


def norm(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def main(paths):
    missing = []
    for path in paths:
        for line in open(path, encoding="utf-8"):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            name, _, want = line.partition("==")
            try:
                have = version(norm(name.strip()))
            except PackageNotFoundError:
                missing.append(f"{name.strip()} (not installed)")
                continue
            if want and have != want.strip():
                missing.append(f"{name.strip()} {have} != {want.strip()}")
    if missing:
        print("pins not satisfied: " + ", ".join(missing[:5]) + (" ..." if len(missing) > 5 else ""),
              file=sys.stderr)
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
