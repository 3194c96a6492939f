"""Against the obstacle boxes alone (not the floor or the table), per episode of an eval run
on notebook pairs that fix their obstacles: the gripper's smallest signed distance along its
path (cm), and the fraction of subgoal keypoints (every chain generated) inside an obstacle.

Usage: python3 scripts/obstacle_clearance.py runs/eval/<run>/episodes [PAIRS]
(PAIRS: the test set, default assets/testsets/notebook-obstacles.toml; the boxes are the
model's 0.08 x 0.08 x 0.24 m obstacles, turned by their yaw).
"""
import json, math, os, sys, tomllib

HALF = [0.04, 0.04, 0.12]


def box_distance(p, position, quaternion):
    """Signed distance from p to a box at position, yawed by the quaternion (w, x, y, z)."""
    w, _, _, z = quaternion
    yaw = 2 * math.atan2(z, w)
    dx, dy, dz = (p[i] - position[i] for i in range(3))
    c, s = math.cos(-yaw), math.sin(-yaw)
    local = [c * dx - s * dy, s * dx + c * dy, dz]
    q = [abs(local[i]) - HALF[i] for i in range(3)]
    return math.sqrt(sum(max(v, 0) ** 2 for v in q)) + min(max(q), 0)


def main(folder, path="assets/testsets/notebook-obstacles.toml"):
    pairs = {p["name"]: p for p in tomllib.load(open(path, "rb"))["pairs"]}
    clearance = {}
    inside, keypoints = 0, 0
    for f in sorted(os.listdir(folder)):
        if not f.endswith(".json"):
            continue
        record = json.load(open(os.path.join(folder, f)))["record"]
        obstacles = pairs[record["name"]]["obstacles"]
        d = min(
            box_distance(g, o["position"], o["orientation"])
            for g in record["gripper"]
            for o in obstacles
        )
        clearance.setdefault(record["name"], []).append(d)
        for step in record["steps"]:
            for state in (step["generation"] or {}).get("chain", []):
                for k in range(0, len(state), 3):
                    keypoints += 1
                    inside += any(
                        box_distance(state[k : k + 3], o["position"], o["orientation"]) < 0
                        for o in obstacles
                    )
    for name in sorted(clearance, key=lambda n: int(n.split("-")[1])):
        print(name, " ".join(f"{100 * d:6.2f}" for d in clearance[name]))
    entered = sum(d < 0 for ds in clearance.values() for d in ds)
    total = sum(len(ds) for ds in clearance.values())
    print(f"episodes with the gripper inside an obstacle: {entered} of {total}")
    share = inside / keypoints if keypoints else float("nan")
    print(f"subgoal keypoints inside an obstacle: {inside} of {keypoints} ({100 * share:.2f}%)")


if __name__ == "__main__":
    main(*sys.argv[1:3])
