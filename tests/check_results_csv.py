"""results.csv read back with pandas equals results.json, value for value (ctest).

usage: /usr/bin/python3 tests/check_results_csv.py BVHLAB WORKDIR

Runs a small sweep (two layouts, so that some results have columns the others lack, and
an empty scene, whose bounds are null), flattens each result of results.json by the rule
of docs/experiments.md ("The CSV") written again here, and checks that results.csv read
with the documented pandas call has the same columns in the same order and the same
value in every cell; then that `bvhlab summary --csv` prints the file, that a single
`build --json` result gives its one row, and that `bvhlab merge` writes the same CSV.
"""
import json
import math
import os
import shutil
import subprocess
import sys

try:
    import pandas as pd
except ImportError as e:
    sys.exit(f"FAIL: pandas is not importable by {sys.executable} ({e}); scripts/setup.sh installs python3-pandas")

# The call docs/experiments.md gives; the columns named in dtype hold hex digits that
# pandas would otherwise read as numbers when no letter happens to be among them.
TEXT_COLUMNS = ["tool.git_commit", "scene.hash", "experiment.id"]


def read_csv(path):
    return pd.read_csv(path, keep_default_na=False, na_values=[""], float_precision="round_trip",
                       dtype={c: str for c in TEXT_COLUMNS})


def flatten(value, name, out):
    """The rule: objects open into NAME.KEY columns; everything else is one cell."""
    if isinstance(value, dict):
        for k, v in value.items():
            flatten(v, f"{name}.{k}" if name else k, out)
    else:
        assert name not in out, f"two keys flatten to {name}"
        out[name] = value
    return out


def columns_of(results):
    cols = []
    for r in results:
        for c in flatten(r, "", {}):
            if c not in cols:
                cols.append(c)
    return cols


failures = []


def check_cell(where, want, got):
    missing = got is None or (isinstance(got, float) and math.isnan(got))
    if want is None or want == "":  # null, absent and empty text are all an empty cell
        if not missing:
            failures.append(f"{where}: want an empty cell, got {got!r}")
    elif missing:
        failures.append(f"{where}: want {want!r}, got an empty cell")
    elif isinstance(want, list):
        if not isinstance(got, str) or json.loads(got) != want:
            failures.append(f"{where}: want the array {want!r} as JSON text, got {got!r}")
    elif isinstance(want, bool):
        if not isinstance(got, bool) or got != want:
            failures.append(f"{where}: want {want!r}, got {got!r} ({type(got).__name__})")
    elif isinstance(want, (int, float)):
        if isinstance(got, bool) or not isinstance(got, (int, float)) or got != want:
            failures.append(f"{where}: want {want!r}, got {got!r} ({type(got).__name__})")
        elif isinstance(want, int) and abs(want) > 2**53 and isinstance(got, float):
            failures.append(f"{where}: {want} does not survive a float column")
    elif isinstance(want, str):
        # pandas reads a column whose every cell looks like a number (or a boolean) as
        # numbers (booleans), text the JSON holds included (config values such as
        # "bits": "30"); the same value, typed by pandas as docs/experiments.md says.
        if isinstance(got, bool):
            same = want in (("True", "TRUE", "true") if got else ("False", "FALSE", "false"))
        elif isinstance(got, (int, float)):
            try:
                same = float(want) == got and want.strip() == want
            except ValueError:
                same = False
        else:
            same = got == want
        if not same:
            failures.append(f"{where}: want {want!r}, got {got!r} ({type(got).__name__})")
    else:
        failures.append(f"{where}: unexpected JSON value {want!r}")


def compare(csv_path, results, what):
    df = read_csv(csv_path)
    want_cols = columns_of(results)
    if list(df.columns) != want_cols:
        extra = [c for c in df.columns if c not in want_cols]
        lacking = [c for c in want_cols if c not in df.columns]
        failures.append(f"{what}: columns differ from the flattened JSON (extra {extra}, lacking {lacking}, "
                        f"or another order)")
        return df
    if len(df) != len(results):
        failures.append(f"{what}: {len(df)} rows, {len(results)} results")
        return df
    for i, r in enumerate(results):
        flat = flatten(r, "", {})
        row = df.iloc[i]
        for c in want_cols:
            got = row[c]
            if hasattr(got, "item"):  # numpy scalar -> Python
                got = got.item()
            check_cell(f"{what} row {i} column {c}", flat.get(c), got)
    return df


def run(*args):
    p = subprocess.run([bvhlab, *args], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"FAIL: bvhlab {' '.join(args)} exited {p.returncode}:\n{p.stdout}{p.stderr}")
    return p.stdout


bvhlab, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
exp = os.path.join(work, "csv.json")
with open(exp, "w") as f:
    json.dump({"name": "csv", "scenes": ["proc:random:n=2000", "proc:empty"],
               "pipelines": ["median", {"pipeline": "binned_sah", "sweep": {"bins": [8]}},
                             "lbvh+treelet:size=5,iterations=1"],
               "layouts": ["bvh2", "bvh4:collapse=sah"], "threads": [1], "rays": ["primary"],
               "primary_width": 8, "runs": 1}, f)
out = os.path.join(work, "out")
run("run", exp, "--out", out, "--quiet")
results = json.load(open(os.path.join(out, "results.json")))["results"]
csv_path = os.path.join(out, "results.csv")
df = compare(csv_path, results, "results.csv")
for c in ["build.time_ms.median", "rays.primary.mrays_per_s", "layout.width", "scene.bounds.min", "valid"]:
    if c not in df.columns:
        failures.append(f"results.csv: no column {c}")
if len(pd.read_csv(csv_path)) != len(results):  # what a user types first parses too
    failures.append("pd.read_csv(results.csv) with no options: another number of rows")

csv_text = open(csv_path).read()
if run("summary", "--csv", os.path.join(out, "results.json")) != csv_text:
    failures.append("summary --csv of results.json differs from results.csv")
run("merge", out, "--out", os.path.join(work, "merged"))
if open(os.path.join(work, "merged", "results.csv")).read() != csv_text:
    failures.append("merge wrote another results.csv than the run it merged")

one = os.path.join(work, "one.json")
run("build", "proc:random:n=500", "--builder", "binned_sah:bins=8", "--json", one, "--quiet")
with open(os.path.join(work, "one.csv"), "w") as f:
    f.write(run("summary", "--csv", one))
compare(os.path.join(work, "one.csv"), [json.load(open(one))], "summary --csv of one result")

if failures:
    print("\n".join(failures[:40]))
    sys.exit(f"FAIL: {len(failures)} difference(s) between results.csv and results.json")
print(f"ok: {len(results)} results x {len(df.columns)} columns equal in results.csv and results.json")
