"""docs/python.md's example: three trees of one numpy mesh, compared in a table and charts.

usage: PYTHONPATH=build/release/python /usr/bin/python3 docs/examples/python_three_trees.py [OUTDIR]

Writes OUTDIR/three_trees.csv (one row per tree), OUTDIR/three_trees.png (SAH and
node tests per ray, per ray set) and OUTDIR/three_trees_primary.png (node tests per
pixel of the primary rays). OUTDIR defaults to the current directory.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import bvhlab

out = sys.argv[1] if len(sys.argv) > 1 else "."
os.makedirs(out, exist_ok=True)

# A mesh made in numpy: a UV sphere (small, finely tessellated triangles) standing on a
# ground plane of two large triangles: small and large triangles side by side.
n_lat, n_lon = 48, 96
lat = np.linspace(0.0, np.pi, n_lat + 1)
lon = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
la, lo = np.meshgrid(lat, lon, indexing="ij")
sphere = np.stack([np.sin(la) * np.cos(lo), np.sin(la) * np.sin(lo), np.cos(la) + 1.0], axis=-1).reshape(-1, 3)
i, j = np.meshgrid(np.arange(n_lat), np.arange(n_lon), indexing="ij")
a = (i * n_lon + j).ravel()
b = (i * n_lon + (j + 1) % n_lon).ravel()
c, d = a + n_lon, b + n_lon
sphere_tris = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
ground = np.array([[-4.0, -4.0, 0.0], [4.0, -4.0, 0.0], [4.0, 4.0, 0.0], [-4.0, 4.0, 0.0]])
vertices = np.concatenate([sphere, ground])
k = len(sphere)
triangles = np.concatenate([sphere_tris, [[k, k + 1, k + 2], [k, k + 2, k + 3]]]).astype(np.int64)

scene = bvhlab.scene_from_arrays(vertices, triangles, name="sphere_on_plane")
print(scene)

width = 64
rows, images = [], {}
for pipeline in ["median", "binned_sah", "lbvh+treelet"]:
    tree = bvhlab.build(scene, pipeline, threads=2)
    problems = tree.check()
    if problems:
        sys.exit(f"{pipeline}: invalid tree: {problems[0]}")
    ev = bvhlab.evaluate(scene, tree, rays=["primary", "diffuse"], width=width, threads=2, embree_native=False)
    row = {"pipeline": pipeline, "nodes": len(tree.nodes), "sah": tree.sah(),
           "build_ms": tree.result["build"]["time_ms"]["median"]}
    for s in ["primary", "diffuse"]:
        row[f"{s} node tests/ray"] = ev["rays"][s]["node_tests"]["mean"]
        row[f"{s} tri tests/ray"] = ev["rays"][s]["tri_tests"]["mean"]
    rows.append(row)
    images[pipeline] = ev.counts["primary"]["node_tests"].reshape(width, width)

df = pd.DataFrame(rows).set_index("pipeline")
df.to_csv(os.path.join(out, "three_trees.csv"))
print(df.round(2).to_string())

fig, axes = plt.subplots(1, 2, figsize=(10, 4))
df["sah"].plot.bar(ax=axes[0], title="SAH cost (lower is better)", rot=0)
df[["primary node tests/ray", "diffuse node tests/ray"]].plot.bar(ax=axes[1], title="node tests per ray", rot=0)
fig.tight_layout()
fig.savefig(os.path.join(out, "three_trees.png"), dpi=100)

vmax = max(im.max() for im in images.values())
fig, axes = plt.subplots(1, 3, figsize=(12, 4))
for ax, (pipeline, im) in zip(axes, images.items()):
    shown = ax.imshow(im, cmap="turbo", vmin=0, vmax=vmax)
    ax.set_title(f"{pipeline}\n{im.mean():.1f} node tests/ray")
    ax.axis("off")
fig.colorbar(shown, ax=axes, shrink=0.8, label="node tests per primary ray")
fig.savefig(os.path.join(out, "three_trees_primary.png"), dpi=100)
print(f"wrote three_trees.csv, three_trees.png and three_trees_primary.png in {out}")
