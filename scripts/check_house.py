#!/usr/bin/env python3
"""The house's rules, checked against the tree as it is (run by scripts/test.sh):

- every workspace crate stands in ARCHITECTURE.md's table of crates, in the folder the table
  gives, and no crate of the table is missing from the workspace;
- every dependency follows the table's layers: a crate depends only on crates of a lower
  layer, or of its own layer and part that stand above it in the table; a dev-dependency
  (tests, benches) may reach any crate of its own layer, never a higher layer;
- no tracked file over 5 MB outside assets/models/ (weights stay out of git);
- no Rust source over 400 lines outside tests (a file's `#[cfg(test)] mod tests` block and
  files of tests/ folders do not count).

`--self-test` plants a wrong dependency, a crate missing from the table, a large file and a
long file into copies of what it reads, and fails unless each is caught.
"""

import argparse
import copy
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAX_BYTES = 5 * 1024 * 1024
MAX_LINES = 400
TABLE_START = "<!-- crates: checked by scripts/check_house.py -->"


def read_table(text):
    """The table's rows in order: (layer, part, crate, folder)."""
    if TABLE_START not in text:
        raise SystemExit(f"ARCHITECTURE.md has no `{TABLE_START}` before its table of crates")
    rows = []
    for line in text.split(TABLE_START, 1)[1].splitlines()[1:]:
        line = line.strip()
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) < 4 or not cells[0].isdigit():
            continue  # the header and its rule
        crate = cells[2].strip("`")
        folder = cells[3].strip("`").rstrip("/")
        rows.append((int(cells[0]), cells[1], crate, folder))
    return rows


def metadata():
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)


def crate_problems(rows, meta):
    problems = []
    place = {crate: (i, layer, part, folder) for i, (layer, part, crate, folder) in enumerate(rows)}
    ours = {}
    for p in meta["packages"]:
        folder = os.path.relpath(os.path.dirname(p["manifest_path"]), ROOT)
        ours[p["name"]] = folder
        if p["name"] not in place:
            problems.append(f"crate {p['name']} ({folder}) is not in ARCHITECTURE.md's table")
        elif place[p["name"]][3] != folder:
            problems.append(
                f"crate {p['name']} is in {folder}, but the table says {place[p['name']][3]}")
    for crate in place:
        if crate not in ours:
            problems.append(f"the table lists {crate}, which is not a workspace crate")
    for p in meta["packages"]:
        me = place.get(p["name"])
        if me is None:
            continue
        for dep in p["dependencies"]:
            them = place.get(dep["name"])
            if them is None or dep["name"] == p["name"]:
                continue
            row, layer, part, _ = me
            trow, tlayer, tpart, _ = them
            kind = dep.get("kind") or "normal"
            if tlayer < layer:
                continue
            if tlayer == layer and tpart == part and trow < row:
                continue
            if kind == "dev" and tlayer == layer:
                continue
            problems.append(
                f"{p['name']} (layer {layer}, {part}) depends on {dep['name']} "
                f"(layer {tlayer}, {tpart}) as a {kind} dependency, which its layer may not")
    return problems


def tracked_files():
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                         capture_output=True).stdout
    return [f for f in out.decode().split("\0") if f]


def size_problems(sizes):
    return [f"{f} is {n / 1e6:.1f} MB: files over 5 MB belong outside git (or are a shipped "
            f"model under assets/models/)"
            for f, n in sizes.items() if n > MAX_BYTES and not f.startswith("assets/models/")]


def is_test_file(path):
    parts = path.split("/")
    name = parts[-1]
    return ("tests" in parts[:-1] or name == "tests.rs" or name.endswith("_tests.rs")
            or "fuzz" in parts)


def code_lines(text):
    """Lines before a trailing `#[cfg(test)] mod tests` block."""
    lines = text.split("\n")
    for i, line in enumerate(lines):
        if line.startswith("#[cfg(test)]") and any(
                re.match(r"(pub(\(crate\))? )?mod tests", l) for l in lines[i + 1:i + 3]):
            return i
    return len(lines)


def length_problems(texts):
    return [f"{f} has {n} lines outside its tests (at most {MAX_LINES}): split it by idea"
            for f, n in ((f, code_lines(t)) for f, t in texts.items()) if n > MAX_LINES]


def check(rows, meta, sizes, texts):
    return crate_problems(rows, meta) + size_problems(sizes) + length_problems(texts)


def gather():
    with open(os.path.join(ROOT, "ARCHITECTURE.md"), encoding="utf-8") as f:
        rows = read_table(f.read())
    files = tracked_files()
    sizes = {}
    texts = {}
    for f in files:
        path = os.path.join(ROOT, f)
        if not os.path.isfile(path):
            continue  # deleted in the work tree, not yet in the index
        sizes[f] = os.path.getsize(path)
        if f.endswith(".rs") and not is_test_file(f):
            with open(path, encoding="utf-8") as h:
                texts[f] = h.read()
    return rows, metadata(), sizes, texts


def self_test(rows, meta, sizes, texts):
    """Each planted fault is caught, and the tree as it is gives no other problem."""
    base = set(check(rows, meta, sizes, texts))
    failures = []

    def planted(name, problems, needle):
        new = [p for p in problems if p not in base]
        if not any(needle in p for p in new):
            failures.append(f"planted {name} was not caught (new problems: {new})")

    lowest = min(rows, key=lambda r: (r[0], rows.index(r)))[2]
    highest = max(rows, key=lambda r: (r[0], rows.index(r)))[2]
    wrong = copy.deepcopy(meta)
    for p in wrong["packages"]:
        if p["name"] == lowest:
            p["dependencies"].append({"name": highest, "kind": None})
    planted(f"dependency {lowest} -> {highest}", check(rows, wrong, sizes, texts),
            f"{lowest} (layer")
    dev = copy.deepcopy(meta)
    for p in dev["packages"]:
        if p["name"] == lowest:
            p["dependencies"].append({"name": highest, "kind": "dev"})
    planted(f"dev-dependency {lowest} -> {highest}", check(rows, dev, sizes, texts),
            "as a dev dependency")
    planted("crate missing from the table",
            check([r for r in rows if r[2] != highest], meta, sizes, texts),
            f"crate {highest} (")
    planted("large file", check(rows, meta, {**sizes, "assets/study/big.bin": MAX_BYTES + 1},
                                texts), "assets/study/big.bin")
    planted("long file", check(rows, meta, sizes,
                               {**texts, "sim/src/long.rs": "x\n" * (MAX_LINES + 1)}),
            "sim/src/long.rs")
    short_with_tests = "x\n" * 10 + "#[cfg(test)]\nmod tests {\n" + "x\n" * 900 + "}\n"
    if length_problems({"a.rs": short_with_tests}):
        failures.append("a short file with a long tests block was counted as long")
    return failures


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--self-test", action="store_true",
                        help="plant faults and check that each is caught")
    args = parser.parse_args()
    gathered = gather()
    if args.self_test:
        failures = self_test(*gathered)
        for f in failures:
            print(f"check_house self-test: {f}", file=sys.stderr)
        if failures:
            return 1
        print("check_house self-test: every planted fault caught")
        return 0
    problems = check(*gathered)
    for p in problems:
        print(f"check_house: {p}", file=sys.stderr)
    if problems:
        return 1
    rows = gathered[0]
    print(f"check_house: {len(rows)} crates by their layers, file sizes and lengths as the "
          "house wants them")
    return 0


if __name__ == "__main__":
    sys.exit(main())
