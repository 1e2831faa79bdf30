#!/usr/bin/env python3
"""Chooses the 14 landmark vertices of DESIGN §4 on the MakeHuman hm08 body from the anatomy.

Run once (python3 scripts/choose_landmarks.py [ASSETS_DIR]); its output is kept, versioned, in
data/landmarks/hm08.json. Each rule below finds the surface vertex that matches the anatomical
definition of the landmark relative to the default skeleton's joints (means of vertex lists,
rigs/default.mhskel). Units: MakeHuman decimetres; Y up, the body faces +Z, its left is +X.
Standard library only, so it runs without numpy.
"""
import json
import math
import sys
from pathlib import Path

assets = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "shared" / "makehuman")
NBODY = 13380

V = []
body_faces = []
group = None
for line in open(assets / "base" / "base.obj"):
    if line.startswith("v "):
        V.append(tuple(float(x) for x in line.split()[1:4]))
    elif line.startswith("g "):
        group = line.split()[1]
    elif line.startswith("f ") and group == "body":
        body_faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
on_body = sorted({v for f in body_faces for v in f})
assert max(on_body) < NBODY

skel = json.load(open(assets / "rigs" / "default.mhskel"))
def joint(name):
    idx = skel["joints"][name]
    return tuple(sum(V[i][k] for i in idx) / len(idx) for k in range(3))
def head(bone): return joint(skel["bones"][bone]["head"])
def tail(bone): return joint(skel["bones"][bone]["tail"])

def dist(a, b): return math.dist(a, b)
def near(p, r): return [i for i in on_body if dist(V[i], p) < r]

def argmax(cands, key): return max(cands, key=key)
def argmin(cands, key): return min(cands, key=key)

L = {}
# head_top: the vertex of the head with the highest y (vertex of the skull, near the midline).
L["head_top"] = argmax(on_body, key=lambda i: V[i][1])
# sternum (suprasternale, jugular notch): the front midline vertex closest to the base of the
# neck, i.e. to the head of neck01 moved forward; the notch is the deepest front point there.
n = head("neck01")
mid = [i for i in on_body if abs(V[i][0]) < 0.05 and V[i][2] > n[2] and abs(V[i][1] - n[1]) < 0.8]
L["sternum"] = argmin(mid, key=lambda i: (V[i][1] - (n[1] - 0.15)) ** 2 + 0.25 * (V[i][2] - n[2]) ** 2)
# navel: the most posterior (deepest) front-midline vertex in the belly between spine04 and spine02.
lo, hi = head("spine04")[1], head("spine02")[1]
belly = [i for i in on_body if abs(V[i][0]) < 0.03 and V[i][2] > 0.2 and lo < V[i][1] < hi]
# The navel is a pit: among front-midline vertices, the one furthest behind the line between its
# neighbours above and below; approximated by the minimum of z minus a linear fit of z over y.
ys = [V[i][1] for i in belly]; zs = [V[i][2] for i in belly]
my, mz = sum(ys) / len(ys), sum(zs) / len(zs)
slope = sum((y - my) * (z - mz) for y, z in zip(ys, zs)) / sum((y - my) ** 2 for y in ys)
L["navel"] = argmin(belly, key=lambda i: V[i][2] - (mz + slope * (V[i][1] - my)))
# crotch: the lowest midline vertex of the torso between the thighs.
h = head("spine05")
crotch = [i for i in on_body if abs(V[i][0]) < 0.05 and V[i][1] < h[1] and abs(V[i][2] - h[2]) < 1.5]
L["crotch"] = argmin(crotch, key=lambda i: V[i][1])

for side, sgn in (("l", 1), ("r", -1)):
    S = side.upper()
    # acromion: the lateral tip of the shoulder, on top of the shoulder joint (head of
    # upperarm01): the highest vertex in a 3 cm wide band centred 1 cm lateral of the joint.
    j = head(f"upperarm01.{S}")
    cand = [i for i in on_body if abs(V[i][0] - (j[0] + sgn * 0.1)) < 0.15 and abs(V[i][2] - j[2]) < 0.6]
    L[f"acromion_{side}"] = argmax(cand, key=lambda i: V[i][1])
    # elbow (olecranon, the tip of the ulna behind the joint): the ring of vertices around the
    # elbow joint (within 1 cm along the arm's axis, the mean of the upper arm's and the forearm's
    # directions) and the one furthest in the direction of -z made perpendicular to that axis. The
    # most posterior vertex of a ball around the joint lies up the back of the upper arm instead.
    e, s0, w0 = head(f"lowerarm01.{S}"), head(f"upperarm01.{S}"), head(f"wrist.{S}")
    def unit(v): n = math.sqrt(sum(c * c for c in v)); return [c / n for c in v]
    ax = unit([a - b for a, b in zip(unit([e[k] - s0[k] for k in range(3)]),
                                     [-c for c in unit([w0[k] - e[k] for k in range(3)])])])
    back = unit([(-1.0 if k == 2 else 0.0) + ax[2] * ax[k] for k in range(3)])
    ring = [i for i in near(e, 0.8) if abs(sum((V[i][k] - e[k]) * ax[k] for k in range(3))) < 0.1]
    L[f"elbow_{side}"] = argmax(ring, key=lambda i: sum((V[i][k] - e[k]) * back[k] for k in range(3)))
    # wrist (ulnar styloid): the forearm points forward in the MakeHuman rest pose, so take the
    # ring of vertices around the wrist joint (within 1 cm along the forearm axis) and the one
    # furthest in the direction of -z made perpendicular to the axis (the dorsal-ulnar side).
    w, e2 = head(f"wrist.{S}"), head(f"lowerarm01.{S}")
    ax = [w[k] - e2[k] for k in range(3)]; na = math.sqrt(sum(c * c for c in ax)); ax = [c / na for c in ax]
    back = [(-1.0 if k == 2 else 0.0) + ax[2] * ax[k] for k in range(3)]  # -z minus its axial part
    def along(i): return sum((V[i][k] - w[k]) * ax[k] for k in range(3))
    ring = [i for i in near(w, 0.6) if abs(along(i)) < 0.1]
    L[f"wrist_{side}"] = argmax(ring, key=lambda i: sum((V[i][k] - w[k]) * back[k] for k in range(3)))
    # knee (front of the patella): the most anterior vertex within 0.9 dm of the knee joint.
    k = head(f"lowerleg01.{S}")
    L[f"knee_{side}"] = argmax(near(k, 0.9), key=lambda i: V[i][2])
    # ankle (lateral malleolus): the most lateral vertex within 1 cm of the ankle joint's height
    # (and 8 cm of the joint). The most lateral vertex of a ball around the joint lies on the side
    # of the foot, 3 cm above the sole.
    a = head(f"foot.{S}")
    L[f"ankle_{side}"] = argmax([i for i in near(a, 0.8) if abs(V[i][1] - a[1]) < 0.1],
                                key=lambda i: sgn * V[i][0])

# --- Measurement levels (DESIGN §10): fixed template vertices whose height defines the plane.
# Torso = vertices whose dominant weight belongs to a MakeHuman bone that collapses to lower_back
# or upper_back (DESIGN §3 mapping: root, spine05..01, breast.*).
weights = json.load(open(assets / "rigs" / "default_weights.mhw"))["weights"]
TORSO_BONES = {"root", "spine05", "spine04", "spine03", "spine02", "spine01", "breast.L", "breast.R"}
best = {}
for bone, pairs in weights.items():
    for vi, w in pairs:
        if vi < NBODY and w > best.get(vi, (0, ""))[0]:
            best[vi] = (w, bone)
torso = [i for i in on_body if best.get(i, (0, ""))[1] in TORSO_BONES]

def hull_perimeter(pts):
    pts = sorted(set(pts))
    if len(pts) < 3: return 0.0
    def cross(o, a, b): return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lo, hi = [], []
    for p in pts:
        while len(lo) >= 2 and cross(lo[-2], lo[-1], p) <= 0: lo.pop()
        lo.append(p)
    for p in reversed(pts):
        while len(hi) >= 2 and cross(hi[-2], hi[-1], p) <= 0: hi.pop()
        hi.append(p)
    h = lo[:-1] + hi[:-1]
    return sum(math.dist(h[k], h[(k + 1) % len(h)]) for k in range(len(h)))

tset = set(torso)
tfaces = [f for f in body_faces if all(v in tset for v in f)]
def section(y):
    pts = []
    for f in tfaces:
        for a, b in zip(f, f[1:] + f[:1]):
            ya, yb = V[a][1], V[b][1]
            if (ya - y) * (yb - y) < 0:
                t = (y - ya) / (yb - ya)
                pts.append((V[a][0] + t * (V[b][0] - V[a][0]), V[a][2] + t * (V[b][2] - V[a][2])))
    return hull_perimeter(pts)

def level_vertex(y):  # the front-midline torso vertex closest to height y
    return argmin([i for i in torso if abs(V[i][0]) < 0.05 and V[i][2] > 0], key=lambda i: abs(V[i][1] - y))

navel_y, crotch_y = V[L["navel"]][1], V[L["crotch"]][1]
# chest: the bust line, the height of the nipple (tail of MakeHuman's breast.L bone, one vertex).
nipple = skel["joints"][skel["bones"]["breast.L"]["tail"]][0]
levels = {"chest": nipple}
# waist: the narrowest torso level between the navel and the bust line.
ys = [navel_y + k * (V[nipple][1] - navel_y) / 40 for k in range(1, 40)]
levels["waist"] = level_vertex(min(ys, key=section))
# hip: the widest torso level of the buttocks, between the crotch and the navel.
ys = [crotch_y + k * (navel_y - crotch_y) / 40 for k in range(2, 39)]
levels["hip"] = level_vertex(max(ys, key=section))
for k, i in levels.items():
    print(f"level {k:6s} {i:6d}  y={V[i][1]:+.3f} dm  perimeter {section(V[i][1]):.3f} dm", file=sys.stderr)

order = ["head_top", "sternum", "navel", "crotch", "acromion_l", "acromion_r", "elbow_l", "elbow_r",
         "wrist_l", "wrist_r", "knee_l", "knee_r", "ankle_l", "ankle_r"]
for name in order:
    i = L[name]
    print(f"{name:12s} {i:6d}  ({V[i][0]:+.3f} {V[i][1]:+.3f} {V[i][2]:+.3f}) dm", file=sys.stderr)
print(json.dumps({"format": "bodyshape-template-landmarks", "version": 1, "topology": "makehuman-hm08-body",
                  "num_vertices": NBODY, "landmarks": {k: L[k] for k in order},
                  "measurement_levels": levels}, indent=2))
