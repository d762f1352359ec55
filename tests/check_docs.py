#!/usr/bin/env python3
"""Numbers and commands the docs state about the tool, checked against the tool's own
output, so that they cannot drift from it again:
  - the README's command block reads no tree file that no command before it writes;
  - lbvh's SAH premium over binned_sah reads the same in `bvhlab builders` and in
    docs/builders.md;
  - the diffuse rays per primary hit that docs/evaluation.md and docs/builders.md state
    are what `bvhlab eval` traces;
  - the quick start's description of its builders matches its pipelines;
  - every triangle count "NAME (N triangles)" or "| NAME (Nk) |" that the docs give for
    a cgal: mesh or a shared scene equals `bvhlab info` (shared scenes when present).
Usage: check_docs.py BVHLAB SOURCE_DIR SCRATCH"""
import json
import os
import re
import shlex
import subprocess
import sys

bvhlab, src, scratch = sys.argv[1:4]
os.makedirs(scratch, exist_ok=True)
failures = []


def fail(msg):
    failures.append(msg)


def read(rel):
    with open(os.path.join(src, rel)) as f:
        return f.read()


def run(*args):
    return subprocess.run([bvhlab, *args], check=True, capture_output=True, text=True).stdout


# 1. README: a --tree that is read must have been written before.
readme = read("README.md")
written = set()
for block in re.findall(r"```\n(.*?)```", readme, re.S):
    lines, cur = [], ""
    for line in block.splitlines():
        cur += line.split("#")[0].rstrip().rstrip("\\") + " "
        if not line.rstrip().endswith("\\"):
            lines.append(cur.strip())
            cur = ""
    for cmd in lines:
        words = shlex.split(cmd) if cmd.startswith("bvhlab ") else []
        if len(words) < 2 or "--tree" not in words:
            continue
        tree = words[words.index("--tree") + 1]
        if words[1] == "build":
            written.add(tree)
        elif tree not in written:
            fail(f"README.md: '{cmd}' reads {tree}, which no command before it builds")

# 2. lbvh's SAH premium: the registry's summary and docs/builders.md.
stages = json.loads(run("builders", "--json"))["stages"]
lbvh = next(s for s in stages if s["name"] == "lbvh")["summary"]
m_tool = re.search(r"\+(\d+)-(\d+)% SAH", lbvh)
m_doc = re.search(r"\+(\d+)–(\d+)% SAH over binned_sah", read("docs/builders.md"))
if not m_tool or not m_doc or m_tool.groups() != m_doc.groups():
    fail(f"lbvh's SAH over binned_sah: `bvhlab builders` says {m_tool and m_tool.group(0)}, "
         f"docs/builders.md {m_doc and m_doc.group(0)}")

# 3. Diffuse rays per primary hit.
tree = os.path.join(scratch, "bunny.bvh")
run("build", "cgal:bunny00", "--builder", "binned_sah", "--tree", tree, "--quiet")
out = os.path.join(scratch, "eval.json")
run("eval", "cgal:bunny00", "--tree", tree, "--rays", "primary,diffuse", "--width", "32", "--no-embree",
    "--exact-rays", "0", "--json", out, "--quiet")
rays = json.load(open(out))["rays"]
per_hit = rays["diffuse"]["count"] / rays["primary"]["hits"]
m_eval = re.search(r"\| `diffuse` \| (\d+) cosine-weighted bounces per primary hit", read("docs/evaluation.md"))
m_build = re.search(r"diffuse (\d+) per primary hit", read("docs/builders.md"))
for name, m in (("docs/evaluation.md", m_eval), ("docs/builders.md", m_build)):
    if not m or int(m.group(1)) != per_hit:
        fail(f"{name}: diffuse rays per primary hit {m and m.group(1)}, the tool traces {per_hit:g}")

# 4. The quick start's description against its pipelines.
qs = json.loads(read("experiments/configs/quickstart.json"))
builders_run = {p.split("+")[0].split(":")[0] for p in qs["pipelines"]}
ours = {s["name"] for s in stages if s["kind"] == "builder"}
left_out = sorted(ours - builders_run)
for where, text in (("quickstart.json", qs["description"]),
                    ("docs/experiments.md", next(l for l in read("docs/experiments.md").splitlines()
                                                 if l.startswith("| quickstart.json")))):
    if left_out and "every builder" in text and not all(b in text for b in left_out):
        fail(f"{where} says every builder, but the quick start leaves out {', '.join(left_out)}")

# 5. Triangle counts stated in the docs.
shared = os.path.join(src, "..", "shared", "scenes")
counts = {}


def triangles(scene):
    if scene not in counts:
        info = run("info", scene)
        counts[scene] = int(re.search(r"^triangles\s+(\d+)", info, re.M).group(1))
    return counts[scene]


for rel in ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(src, "docs")) if f.endswith(".md")):
    text = read(rel)
    for name, n in re.findall(r"\*\*(\w+)\.obj\*\* \((\d+) triangles\)", text):
        path = os.path.join(shared, name + ".obj")
        if os.path.exists(path) and triangles(path) != int(n):
            fail(f"{rel}: {name}.obj has {triangles(path)} triangles, not {n}")
    for name, k in re.findall(r"\| (sponza|sibenik|conference|classroom) \((\d+)k\) \|", text):
        path = os.path.join(shared, name + ".obj")
        if os.path.exists(path) and round(triangles(path) / 1000) != int(k):
            fail(f"{rel}: {name} has {triangles(path)} triangles, not {k}k")
    for name, n in re.findall(r"cgal:(\w+) \(([\d,]+) triangles\)", text):
        if triangles("cgal:" + name) != int(n.replace(",", "")):
            fail(f"{rel}: cgal:{name} has {triangles('cgal:' + name)} triangles, not {n}")

for f in failures:
    print("docs drift:", f)
sys.exit(1 if failures else 0)
