#!/usr/bin/env python3
"""Scores a `navgate replay --loops on` run's loop detection against the dataset's truth.

    tools/loop-score.py DATASET RUNDIR [--radius-m 10] [--heading-deg 45]

A SIFT fingerprint is a true revisit when an earlier SIFT fingerprint lies within
--radius-m (true positions) with a heading within --heading-deg, and more than 60 m of path
before it. Recall = revisits with an accepted loop to a true match / true revisits;
precision = accepted loops whose two fingerprints are within --radius-m / accepted loops.
Last line: one JSON object.
"""
import bisect, csv, json, math, sys


def main():
    args = sys.argv[1:]
    if len(args) < 2:
        sys.exit(__doc__)
    dataset, run = args[0], args[1]
    radius = float(args[args.index("--radius-m") + 1]) if "--radius-m" in args else 10.0
    heading = float(args[args.index("--heading-deg") + 1]) if "--heading-deg" in args else 45.0
    truth = list(csv.DictReader(open(f"{dataset}/groundtruth.csv")))
    ts = [float(r["t"]) for r in truth]
    path = [0.0]
    for a, b in zip(truth, truth[1:]):
        path.append(path[-1] + math.hypot(float(b["east"]) - float(a["east"]),
                                          float(b["north"]) - float(a["north"])))

    def at(t):
        k = min(max(bisect.bisect_left(ts, t), 0), len(ts) - 1)
        r = truth[k]
        return float(r["east"]), float(r["north"]), float(r["yaw"]), path[k]

    def same_place(ta, tb):
        a, b = at(ta), at(tb)
        dyaw = abs((a[2] - b[2] + math.pi) % (2 * math.pi) - math.pi)
        return (math.hypot(a[0] - b[0], a[1] - b[1]) <= radius
                and math.degrees(dyaw) <= heading and abs(a[3] - b[3]) > 60.0)

    sift = [(int(r["node"]), float(r["t"])) for r in csv.DictReader(open(f"{run}/sift.csv"))]
    loops = list(csv.DictReader(open(f"{run}/loops.csv")))
    accepted = {}
    for r in loops:
        if r["accepted"] == "1":
            q = int(r["query"])
            # The topology keeps the candidate with the most pose inliers.
            if q not in accepted or int(r["pose_inliers"]) > accepted[q][1]:
                accepted[q] = (float(r["candidate_t"]), int(r["pose_inliers"]), float(r["query_t"]))
    revisits, found, false = 0, 0, 0
    for i, (node, t) in enumerate(sift):
        is_revisit = any(same_place(t, t0) for _, t0 in sift[:i])
        revisits += is_revisit
        if node in accepted:
            ok = same_place(t, accepted[node][0])
            found += is_revisit and ok
            false += not ok
    n_acc = len(accepted)
    out = {
        "sift_fingerprints": len(sift), "true_revisits": revisits, "loops_accepted": n_acc,
        "correct": n_acc - false, "false": false,
        "precision": (n_acc - false) / n_acc if n_acc else None,
        "recall": found / revisits if revisits else None,
    }
    print(f"revisits {revisits}, accepted {n_acc} ({false} false), found {found}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
