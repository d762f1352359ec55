"""Heatmaps of `bvhlab eval --heatmap`, before any drawing: their files read and checked,
the groups that share a figure, and the two heatmaps --diff A,B names. Every check here
runs before the first file is written; heatmap_charts draws them.

Per-pixel traversal cost of the primary rays (the picture of Stich et al. 2009, Fig. 1),
as `bvhlab eval --heatmap DIR` writes it: STEM.QUANTITY.npy (uint32, height x width,
row 0 at the top) and its sidecar STEM.QUANTITY.json (bvhlab.heatmap/1).
"""
import os

from .common import fail, import_numpy, read_json, safe

HEATMAP_SCHEMA = "bvhlab.heatmap/1"
QUANTITY_TEXT = {"node_tests": "node (box) tests", "tri_tests": "triangle tests",
                 "total_tests": "node + triangle tests"}
SIDECAR_FIELDS = ["scene", "label", "pipeline", "layout", "quantity", "width", "height", "camera", "npy", "dtype"]


def load_heatmap(path, side=None):
    """{path, side, data}: a sidecar and its counts, checked against each other."""
    if side is None:
        if not os.path.exists(path):
            fail(f"{path}: no such file (a heatmap's .npy needs the .json sidecar bvhlab eval --heatmap writes beside it)")
        side = read_json(path)
    if not isinstance(side, dict) or side.get("schema") != HEATMAP_SCHEMA:
        fail(f"{path}: not a {HEATMAP_SCHEMA} file")
    missing = [k for k in SIDECAR_FIELDS if k not in side]
    if missing or not isinstance(side["scene"], dict) or "name" not in side["scene"]:
        fail(f"{path}: a heatmap sidecar without {', '.join(missing or ['scene.name'])}")
    np = import_numpy()
    npy = os.path.join(os.path.dirname(path), side["npy"])
    try:
        data = np.load(npy, allow_pickle=False)
    except OSError as e:
        fail(f"{npy}: {e.strerror or e}")
    except ValueError as e:
        fail(f"{npy}: not a .npy file ({e})")
    want = (side["height"], side["width"])
    if data.shape != want or data.dtype != np.dtype(side["dtype"]):
        fail(f"{npy}: holds {data.dtype.str} {'x'.join(map(str, data.shape))}, its sidecar {path} says "
             f"{side['dtype']} {want[0]}x{want[1]}")
    return {"path": path, "side": side, "data": data}


def heatmaps_in_dir(d, allow_empty=False):
    found = []
    for name in sorted(os.listdir(d)):
        path = os.path.join(d, name)
        if not name.endswith(".json") or not os.path.isfile(path):
            continue
        data = read_json(path)
        if isinstance(data, dict) and data.get("schema") == HEATMAP_SCHEMA:
            found.append(load_heatmap(path, data))
    if not found and not allow_empty:
        fail(f"{d}: holds no heatmaps (the .json sidecars bvhlab eval --heatmap writes)")
    return found


def heatmap_groups(hms):
    """One figure shows one picture: the heatmaps of one scene (name and hash),
    resolution and camera form a group; each group gets its own figures. Repeated files
    (a directory and a file in it) count once. Sets each heatmap's name (unique in its
    group) and returns [{"tag", "heatmaps"}], "tag" naming the group's figures."""
    seen, groups = set(), {}
    for h in hms:
        real = os.path.realpath(h["path"])
        if real in seen:
            continue
        seen.add(real)
        s = h["side"]
        key = (s["scene"]["name"], s["scene"].get("hash"), s["width"], s["height"], (s["camera"] or {}).get("name"))
        groups.setdefault(key, []).append(h)
    # By the scene alone, as before groups, unless one call holds a scene at several
    # resolutions or cameras (or two scenes of one name): their figures need more.
    per_scene = {}
    for key in groups:
        per_scene.setdefault(safe(key[0]), []).append(key)
    out = []
    for key, members in groups.items():
        name, digest, width, height, camera = key
        tag = safe(name)
        if len(per_scene[tag]) > 1:
            tag += f"_{width}x{height}_{safe(str(camera))}"
            if sum(1 for k in per_scene[safe(name)] if k[2:] == key[2:]) > 1:
                tag += f"_{safe(str(digest))}"
        one_layout = len({h["side"]["layout"] for h in members}) == 1
        by_key = {}
        for h in members:
            s = h["side"]
            h["name"] = s["label"] if one_layout else f"{s['label']} [{s['layout']}]"
            k = (h["name"], s["quantity"])
            if k in by_key:
                fail(f"two heatmaps of {h['name']} ({s['quantity']}): {by_key[k]['path']} and {h['path']}")
            by_key[k] = h
        out.append({"tag": tag, "heatmaps": members})
    return out


def resolve_name(token, hms):
    """The heatmap name a --diff token means: a name, or a label or pipeline that names
    one heatmap name alone."""
    names = list(dict.fromkeys(h["name"] for h in hms))
    if token in names:
        return token
    for field in ("label", "pipeline", "tree"):
        hit = list(dict.fromkeys(h["name"] for h in hms if h["side"].get(field) == token))
        if len(hit) == 1:
            return hit[0]
        if len(hit) > 1:
            fail(f"--diff: {token} names several heatmaps ({', '.join(hit)}); give one of these names")
    return None


def parse_diff(text, hms):
    """(A, B) from "A,B" in one group's heatmaps, or None where the group lacks either;
    a name may hold commas (a pipeline's parameters), so every comma is tried as the
    separator."""
    for i, c in enumerate(text):
        if c != ",":
            continue
        a, b = resolve_name(text[:i], hms), resolve_name(text[i + 1:], hms)
        if a and b:
            if a == b:
                fail(f"--diff {text}: names {a} twice")
            return a, b
    return None


def diffs_of(text, groups):
    """--diff per group: [(group, A, B)] for every group holding both; refused where
    none does."""
    found = [(g, *ab) for g in groups for ab in [parse_diff(text, g["heatmaps"])] if ab]
    if not found:
        names = list(dict.fromkeys(h["name"] for g in groups for h in g["heatmaps"]))
        where = " (in no one scene, resolution and camera)" if len(groups) > 1 else ""
        fail(f"--diff {text}: not two of the heatmaps given, as A,B{where} (they are: {', '.join(names)})")
    return found


def quantities_of(hms):
    order = list(QUANTITY_TEXT)
    qs = {h["side"]["quantity"] for h in hms}
    return [q for q in order if q in qs] + sorted(qs - set(order))
