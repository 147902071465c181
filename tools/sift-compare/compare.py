#!/usr/bin/env python3
"""Our SIFT (navgate::vision::sift) against OpenCV's cv2.SIFT_create() on the same images.

Both detectors see the same PNG files and are scored by the same code:
  repeatability  = one-to-one keypoint correspondences / min(#A, #B), both counted in the part
                   of the scene seen by both images (Mikolajczyk et al. 2005); a correspondence
                   is a pair whose positions agree within EPS_PX under the known mapping and
                   whose scales agree within a factor SCALE_RATIO; keypoints that differ only
                   by orientation count once.
  matching score = nearest-neighbour descriptor matches (L2, no ratio test) that are
                   correspondences / min(#A, #B) features in the common part (Mikolajczyk &
                   Schmid 2005).
Known mappings: Middlebury Motorcycle left -> right by its ground-truth disparity, and exact
synthetic transforms (rotation, scale, blur, brightness) of KITTI 06 and Middlebury views.
Timing: median per image of one detect-and-describe on one thread, wall and thread CPU time,
the detectors alternating for --rounds rounds (smallest median per image kept).

Run (from the repository root, venv with opencv-python-headless and numpy):
  cargo build --release --example sift_dump
  VENV/bin/python tools/sift-compare/compare.py [--upsample-too] [--coarse-too]
      [--native]
Prints a table, then a last line of JSON.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import cv2
import numpy as np

EPS_PX = 2.5
SCALE_RATIO = 2 ** 0.5
MARGIN_PX = 8.0
DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data")


def view_320x240(img):
    """Centre crop to 4:3, then INTER_AREA resize to 320x240; returns image, x0 and scale."""
    h, w = img.shape
    cw = min(w, int(round(h * 4 / 3)))
    ch = int(round(cw * 3 / 4))
    x0, y0 = (w - cw) // 2, (h - ch) // 2
    view = cv2.resize(img[y0:y0 + ch, x0:x0 + cw], (320, 240), interpolation=cv2.INTER_AREA)
    return view, x0, y0, 320.0 / cw


def affine_view(a, m, size):
    """Renders B = A warped by the 2x3 map m (A pixel -> B pixel), pre-blurred when shrinking."""
    s = np.sqrt(abs(np.linalg.det(m[:, :2])))
    src = a
    if s < 1.0:
        sigma = 0.5 * np.sqrt(1.0 / (s * s) - 1.0)
        src = cv2.GaussianBlur(a, (0, 0), sigma)
    return cv2.warpAffine(src, m, size, flags=cv2.INTER_LINEAR, borderValue=0)


def transforms(a):
    """(name, B image, 2x3 map A->B or None for identity geometry)."""
    h, w = a.shape
    c = ((w - 1) / 2.0, (h - 1) / 2.0)
    out = []
    for deg in (15, 45):
        m = cv2.getRotationMatrix2D(c, deg, 1.0)
        out.append((f"rot{deg}", affine_view(a, m, (w, h)), m))
    out.append(("rot90", cv2.rotate(a, cv2.ROTATE_90_CLOCKWISE),
                np.array([[0.0, -1.0, h - 1.0], [1.0, 0.0, 0.0]])))
    for s in (0.5, 0.7, 1.4, 2.0):
        m = cv2.getRotationMatrix2D(c, 0.0, s)
        out.append((f"scale{s}", affine_view(a, m, (w, h)), m))
    m = cv2.getRotationMatrix2D(c, 30.0, 0.8)
    out.append(("rot30_scale0.8", affine_view(a, m, (w, h)), m))
    ident = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    out.append(("blur2", cv2.GaussianBlur(a, (0, 0), 2.0), ident))
    dark = np.clip(a.astype(np.float32) * 0.5 + 10.0, 0, 255).round().astype(np.uint8)
    out.append(("bright0.5x+10", dark, ident))
    gamma = (255.0 * (a.astype(np.float32) / 255.0) ** 1.8).round().astype(np.uint8)
    out.append(("gamma1.8", gamma, ident))
    return out


def build_pairs(scratch, native):
    """Writes the images; returns (pairs, timing images)."""
    os.makedirs(scratch, exist_ok=True)
    pairs, base_views = [], []

    def save(name, img):
        path = os.path.join(scratch, name + ".png")
        cv2.imwrite(path, img)
        return name

    mb = os.path.join(DATA, "stereo_pairs_misc", "middlebury_motorcycle")
    left = cv2.imread(os.path.join(mb, "motorcycle_left.png"), cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(os.path.join(mb, "motorcycle_right.png"), cv2.IMREAD_GRAYSCALE)
    disp = np.load(os.path.join(mb, "motorcycle_disp.npz"))["arr_0"]
    lv, x0, y0, s = view_320x240(left)
    rv, _, _, _ = view_320x240(right)
    # Disparity at each view pixel (nearest native pixel), in view pixels.
    vy, vx = np.mgrid[0:240, 0:320]
    nx = np.clip(np.round((vx + 0.5) / s - 0.5 + x0).astype(int), 0, left.shape[1] - 1)
    ny = np.clip(np.round((vy + 0.5) / s - 0.5 + y0).astype(int), 0, left.shape[0] - 1)
    pairs.append(dict(dataset="middlebury", transform="left->right",
                      a=save("mb_left", lv), b=save("mb_right", rv), disp=disp[ny, nx] * s))
    base_views += ["mb_left", "mb_right"]
    if native:
        pairs.append(dict(dataset="middlebury_native", transform="left->right",
                          a=save("mbn_left", left), b=save("mbn_right", right), disp=disp))
    bases = [("middlebury", "mb_left", lv)]
    kitti = os.path.join(DATA, "kitti_odometry", "seq06_frames000-050", "image_l")
    for f in sorted(os.listdir(kitti)):
        v, _, _, _ = view_320x240(cv2.imread(os.path.join(kitti, f), cv2.IMREAD_GRAYSCALE))
        name = save("kitti_" + f[:-4], v)
        base_views.append(name)
        if int(f[:-4]) % 10 == 0:
            bases.append(("kitti06", name, v))
    for ds, name, a in bases:
        for tname, b, m in transforms(a):
            pairs.append(dict(dataset=ds, transform=tname, a=name,
                              b=save(f"{name}_{tname}", b), m=m))
    return pairs, base_views


def read_ours(path):
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if rows.size == 0:
        return np.zeros((0, 2)), np.zeros(0), np.zeros((0, 128), np.float32)
    return rows[:, 0:2], rows[:, 2], rows[:, 6:].astype(np.float32)


def run_opencv(scratch, names, repeats):
    cv2.setNumThreads(1)
    sift = cv2.SIFT_create()
    feats, timing = {}, {}
    for n in names:
        img = cv2.imread(os.path.join(scratch, n + ".png"), cv2.IMREAD_GRAYSCALE)
        wall, cpu = [], []
        for _ in range(repeats):
            t, c = time.perf_counter(), time.thread_time()
            kps, desc = sift.detectAndCompute(img, None)
            cpu.append(time.thread_time() - c)
            wall.append(time.perf_counter() - t)
        pts = np.array([k.pt for k in kps]).reshape(-1, 2)
        sig = np.array([k.size / 2.0 for k in kps])
        d = desc.astype(np.float32) if desc is not None else np.zeros((0, 128), np.float32)
        feats[n] = (pts, sig, d)
        timing[n] = (1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu)))
    return feats, timing


def run_ours(binary, scratch, names, repeats, label, flags):
    out = os.path.join(scratch, label)
    cmd = [binary, "--out", out, "--repeats", str(repeats)] + flags
    cmd += [os.path.join(scratch, n + ".png") for n in names]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "timing.json")) as f:
        t = {e["image"]: (e["median_ms"], e["median_cpu_ms"]) for e in json.load(f)}
    return {n: read_ours(os.path.join(out, n + ".csv")) for n in names}, t


def mapping(pair, shape_a, shape_b):
    """Functions A pts -> (B pts, scale factor, valid) and a mask of B's common part."""
    ha, wa = shape_a
    hb, wb = shape_b

    def inside(p, w, h):
        return ((p[:, 0] >= MARGIN_PX) & (p[:, 0] <= w - 1 - MARGIN_PX)
                & (p[:, 1] >= MARGIN_PX) & (p[:, 1] <= h - 1 - MARGIN_PX))

    if "m" in pair:
        m = pair["m"]
        mi = cv2.invertAffineTransform(m)
        sf = np.sqrt(abs(np.linalg.det(m[:, :2])))

        def fwd(p):
            q = p @ m[:, :2].T + m[:, 2]
            return q, sf, inside(p, wa, ha) & inside(q, wb, hb)

        def b_common(p):
            return inside(p, wb, hb) & inside(p @ mi[:, :2].T + mi[:, 2], wa, ha)
        return fwd, b_common
    d = pair["disp"]
    covered = np.zeros((hb, wb), bool)
    yy, xx = np.nonzero(np.isfinite(d))
    xr = np.round(xx - d[yy, xx]).astype(int)
    ok = (xr >= 0) & (xr < wb)
    covered[yy[ok], xr[ok]] = True
    covered = cv2.dilate(covered.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0

    def fwd(p):
        ix = np.clip(np.round(p[:, 0]).astype(int), 0, wa - 1)
        iy = np.clip(np.round(p[:, 1]).astype(int), 0, ha - 1)
        dd = d[iy, ix]
        valid = np.isfinite(dd) & inside(p, wa, ha)
        q = np.stack([p[:, 0] - np.where(valid, dd, 0.0), p[:, 1]], axis=1)
        return q, 1.0, valid & inside(q, wb, hb)

    def b_common(p):
        ix = np.clip(np.round(p[:, 0]).astype(int), 0, wb - 1)
        iy = np.clip(np.round(p[:, 1]).astype(int), 0, hb - 1)
        return covered[iy, ix] & inside(p, wb, hb)
    return fwd, b_common


def correspond(qa, sa, pb, sb):
    """Boolean matrix: mapped A keypoint i and B keypoint j agree in position and scale."""
    if len(qa) == 0 or len(pb) == 0:
        return np.zeros((len(qa), len(pb)), bool), np.zeros((len(qa), len(pb)))
    dist = np.linalg.norm(qa[:, None, :] - pb[None, :, :], axis=2)
    ratio = np.maximum(sa[:, None] / sb[None, :], sb[None, :] / sa[:, None])
    return (dist <= EPS_PX) & (ratio <= SCALE_RATIO), dist


def score(fa, fb, pair, shape_a, shape_b):
    (pa, sa, da), (pb, sb, db) = fa, fb
    fwd, b_common = mapping(pair, shape_a, shape_b)
    qa, sf, va = fwd(pa)
    vb = b_common(pb)
    qa, sa_m, da = qa[va], sa[va] * sf, da[va]
    pb, sb, db = pb[vb], sb[vb], db[vb]
    n_min = min(len(qa), len(pb))
    if n_min == 0:
        return dict(rep=0.0, ms=0.0, n_a=len(qa), n_b=len(pb))
    # Repeatability on unique locations (orientation duplicates counted once).
    ua = np.unique(np.round(np.c_[qa, sa_m], 3), axis=0, return_index=True)[1]
    ub = np.unique(np.round(np.c_[pb, sb], 3), axis=0, return_index=True)[1]
    ok, dist = correspond(qa[ua], sa_m[ua], pb[ub], sb[ub])
    cand = np.argwhere(ok)
    order = np.argsort(dist[ok])
    used_a, used_b, rep = set(), set(), 0
    for i, j in cand[order]:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            rep += 1
    rep /= min(len(ua), len(ub))
    # Matching score: nearest neighbour in descriptor space.
    d2 = (da * da).sum(1)[:, None] + (db * db).sum(1)[None, :] - 2.0 * da @ db.T
    nn = np.argmin(d2, axis=1)
    ok_all, _ = correspond(qa, sa_m, pb, sb)
    correct = ok_all[np.arange(len(qa)), nn]
    # Ratio test 0.8 (what the high level uses): precision and count.
    srt = np.sort(d2, axis=1)
    second = srt[:, 1] if db.shape[0] > 1 else np.full(len(qa), np.inf)
    keep = np.sqrt(np.maximum(srt[:, 0], 0)) < 0.8 * np.sqrt(np.maximum(second, 0))
    return dict(rep=rep, ms=float(correct.sum()) / n_min, n_a=len(qa), n_b=len(pb),
                ratio_matches=int(keep.sum()), ratio_correct=int((keep & correct).sum()))


def main():
    ap = argparse.ArgumentParser()
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
    ap.add_argument("--bin", default=os.path.join(target, "release", "examples", "sift_dump"),
                    help="sift_dump binary (default: $CARGO_TARGET_DIR or ./target, release)")
    ap.add_argument("--scratch", default=os.path.join(target, "sift-compare"),
                    help="images, CSVs and timings (default: the target dir's sift-compare/)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2, help="timing rounds, detectors alternating")
    ap.add_argument("--upsample-too", action="store_true", help="also our up-sampled first octave")
    ap.add_argument("--coarse-too", action="store_true",
                    help="also up-sampled with input-resolution descriptors")
    ap.add_argument("--native", action="store_true", help="also Middlebury at 741x500")
    args = ap.parse_args()
    img_dir = os.path.join(args.scratch, "images")
    pairs, base_views = build_pairs(img_dir, args.native)
    names = sorted({p["a"] for p in pairs} | {p["b"] for p in pairs} | set(base_views))
    timed = set(base_views)
    detectors = {}
    modes = [("ours", [])] + ([("ours_up", ["--upsample"])] if args.upsample_too else [])
    modes += [("ours_coarse", ["--upsample", "--coarse"])] if args.coarse_too else []
    # Timed images: the detectors alternate for --rounds rounds (the machine is shared);
    # per image the smallest median counts. Then the other images, untimed.
    timing = {}
    for _ in range(args.rounds):
        for label, up in modes + [("opencv", None)]:
            if up is None:
                f, t = run_opencv(img_dir, sorted(timed), args.repeats)
            else:
                f, t = run_ours(args.bin, img_dir, sorted(timed), args.repeats, label, up)
            detectors[label] = f
            prev = timing.setdefault(label, t)
            timing[label] = {n: tuple(map(min, prev[n], t[n])) for n in t}
    rest = sorted(set(names) - timed)
    for label, up in modes + [("opencv", None)]:
        f = run_opencv(img_dir, rest, 1)[0] if up is None else run_ours(
            args.bin, img_dir, rest, 1, label, up)[0]
        detectors[label] = ({**detectors[label], **f}, timing[label])
    shapes = {n: cv2.imread(os.path.join(img_dir, n + ".png"), cv2.IMREAD_GRAYSCALE).shape
              for n in names}
    groups = {}
    for p in pairs:
        key = (p["dataset"], p["transform"])
        for label, (feats, _) in detectors.items():
            s = score(feats[p["a"]], feats[p["b"]], p, shapes[p["a"]], shapes[p["b"]])
            groups.setdefault(key, {}).setdefault(label, []).append(s)
    labels = list(detectors)
    head = f"{'dataset':<18}{'transform':<16}" + "".join(
        f"{l + ' n':>10}{l + ' rep':>12}{l + ' MS':>11}" for l in labels)
    print(head)
    result = {"eps_px": EPS_PX, "scale_ratio": SCALE_RATIO, "rows": [], "timing": {}}
    for (ds, tr), per in groups.items():
        row = {"dataset": ds, "transform": tr}
        line = f"{ds:<18}{tr:<16}"
        for l in labels:
            v = per[l]
            n = float(np.mean([x["n_a"] for x in v]))
            rep, ms = float(np.mean([x["rep"] for x in v])), float(np.mean([x["ms"] for x in v]))
            rm = sum(x.get("ratio_matches", 0) for x in v)
            rc = sum(x.get("ratio_correct", 0) for x in v)
            row[l] = dict(n=n, rep=rep, ms=ms, pairs=len(v), ratio08_matches=rm,
                          ratio08_precision=rc / rm if rm else None)
            line += f"{n:>10.0f}{rep:>12.3f}{ms:>11.3f}"
        result["rows"].append(row)
        print(line)
    print()
    for l in labels:
        t = detectors[l][1]
        wall = float(np.median([t[n][0] for n in timed]))
        cpu = float(np.median([t[n][1] for n in timed]))
        nfeat = float(np.median([len(detectors[l][0][n][1]) for n in timed]))
        result["timing"][l] = dict(images=len(timed), median_wall_ms=wall, median_cpu_ms=cpu,
                                   median_features=nfeat)
        print(f"timing {l:<8} {len(timed)} images 320x240: median wall {wall:.2f} ms, "
              f"median thread CPU {cpu:.2f} ms, median features {nfeat:.0f}")
    for l in labels:
        if l == "opencv":
            continue
        for k in ("rep", "ms"):
            rel = [r[l][k] / r["opencv"][k] for r in result["rows"] if r["opencv"][k] > 0]
            result[f"{l}_{k}_rel_min"] = float(np.min(rel))
            result[f"{l}_{k}_rel_mean"] = float(np.mean(rel))
    print(json.dumps(result, separators=(",", ":")))


if __name__ == "__main__":
    sys.exit(main())
