#!/usr/bin/env python3
"""Reports source files over a line limit and functions over a length limit (issue 14: no file
under plugin/ over 600 lines, no function over 80 lines), and exits 1 if there are any.

Usage: tools/check_sizes.py [--max-file 600] [--max-function 80] [DIR...]   (default: plugin)

Functions (their bodies, first to last line, lambdas included) are found by Universal Ctags
(Debian package universal-ctags, installed by tools/setup.sh): its C++ parser gives each
function's first line and its end line.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

SOURCE_SUFFIXES = (".h", ".hpp", ".cpp", ".cc", ".inl")


def sources(dirs):
    for top in dirs:
        for root, _, files in os.walk(top):
            for name in sorted(files):
                if name.endswith(SOURCE_SUFFIXES):
                    yield os.path.join(root, name)


def functions(path, ctags):
    """(name, first line, last line) of every function defined in the file."""
    out = subprocess.run(
        [ctags, "--output-format=json", "--fields=+ne", "--kinds-c++=f", "--language-force=C++", "-o", "-", path],
        check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        tag = json.loads(line)
        if tag.get("_type") == "tag" and "end" in tag:
            scope = tag.get("scope")
            name = f"{scope}::{tag['name']}" if scope else tag["name"]
            yield name, tag["line"], tag["end"]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--max-file", type=int, default=600, help="most lines a file may have")
    parser.add_argument("--max-function", type=int, default=80, help="most lines a function may have")
    parser.add_argument("dirs", nargs="*", default=["plugin"], help="folders to check (default: plugin)")
    args = parser.parse_args()

    ctags = shutil.which("ctags")
    if ctags is None or "Universal Ctags" not in subprocess.run([ctags, "--version"], capture_output=True,
                                                                text=True).stdout:
        sys.exit("check_sizes.py: needs Universal Ctags as `ctags` (tools/setup.sh installs universal-ctags)")
    for d in args.dirs:
        if not os.path.isdir(d):
            sys.exit(f"check_sizes.py: {d}: not a folder")

    problems, files, funcs = [], 0, 0
    for path in sources(args.dirs):
        files += 1
        with open(path, encoding="utf-8") as f:
            lines = sum(1 for _ in f)
        if lines > args.max_file:
            problems.append(f"{path}: {lines} lines (limit {args.max_file})")
        for name, first, last in functions(path, ctags):
            funcs += 1
            length = last - first + 1
            if length > args.max_function:
                problems.append(f"{path}:{first}: {name} is {length} lines (limit {args.max_function})")
    for p in problems:
        print(p)
    print(f"check_sizes.py: {files} files, {funcs} functions in {', '.join(args.dirs)}: "
          f"{len(problems)} over the limits ({args.max_file} lines a file, {args.max_function} a function)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
