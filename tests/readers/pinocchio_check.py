"""Every shipped serial chain against Pinocchio, the reference rigid-body dynamics library.

usage: pinocchio_check.py CADENCE REPO [--states N] [--seed S] [--shift-com LINK]

Builds each D-H file of REPO/config/robots/ in Pinocchio from the file itself: unperturbed, and
again with each payload a scenario of REPO/config/ puts on it. Modified or standard D-H as the
file says; inertia about the centre of mass in D-H frame i; motor inertia as armature; a locked
joint's body attached to the last moving body at its q = 0 pose; a payload a point mass at
`tool` in the last D-H frame. At N seeded random states it compares M (crba), C·q̇
(rnea(q, q̇, 0) − g), g (computeGeneralizedGravity), τ (rnea), the tool frame's placement and
its Jacobian (linear rows the tool point's velocity, angular rows the angular velocity, both
in base axes: LOCAL_WORLD_ALIGNED) with `CADENCE model --chain FILE --payload KG`. Prints JSON and exits 0 when every difference is ≤ 1e-12, 1 otherwise,
3 when the Python package `pin` is missing. --shift-com LINK moves that link's centre of mass
1 mm along x in Pinocchio's copy only: the check must then fail.
"""
import json
import pathlib
import subprocess
import sys
import tomllib

try:
    import numpy as np
    import pinocchio as pin
except ImportError as e:  # the test says it skipped, unless it is required
    print(f"the Python package pin (Pinocchio) is missing: {e}", file=sys.stderr)
    sys.exit(3)

TOLERANCE = 1e-12


def rot(axis, angle):
    return pin.utils.rotate(axis, angle)


def se3(r, p):
    return pin.SE3(np.asarray(r, dtype=float), np.asarray(p, dtype=float))


def build(chain, payload, shift_com=None):
    """A Pinocchio model of `chain` (the parsed D-H file) with `payload` kg at the tool."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array(chain.get("gravity", [0.0, 0.0, -9.81])), np.zeros(3))
    links = chain["links"]
    modified = chain.get("convention", "modified") == "modified"
    parent, last = 0, None
    fixed = pin.SE3.Identity()
    armature = []
    tool = np.zeros(3)
    for i, link in enumerate(links):
        get = lambda k, d=0.0: float(link.get(k, d))
        if modified:
            tree = se3(rot("x", get("alpha")), [get("a"), 0, 0])
            body_from_dh = pin.SE3.Identity()
        else:
            prev = links[i - 1] if i > 0 else {}
            tree = se3(rot("x", float(prev.get("alpha", 0.0))), [float(prev.get("a", 0.0)), 0, 0])
            body_from_dh = se3(rot("x", get("alpha")), [get("a"), 0, 0])
        # the joint's constant part: Tz(d)·Rz(θ), then the joint's own motion about or along z
        joint_const = se3(rot("z", get("theta")), [0, 0, get("d")])
        ixx, iyy, izz, ixy, iyz, ixz = [float(x) for x in link.get("inertia", [0.0] * 6)]
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        com = np.array([float(x) for x in link.get("com", [0.0, 0.0, 0.0])])
        if shift_com == i:
            com = com + np.array([1e-3, 0.0, 0.0])
        body = body_from_dh.act(pin.Inertia(get("mass"), com, inertia))
        if link.get("locked", False):
            fixed = fixed * tree * joint_const
            model.appendBodyToJoint(last, body, fixed)
        else:
            placement = fixed * tree * joint_const
            kind = pin.JointModelPZ() if link.get("joint", "revolute") == "prismatic" else pin.JointModelRZ()
            last = model.addJoint(parent, kind, placement, f"joint{i + 1}")
            model.appendBodyToJoint(last, body, pin.SE3.Identity())
            armature.append(get("armature"))
            parent = last
            fixed = pin.SE3.Identity()
        if i == len(links) - 1:
            tool_frame = fixed * body_from_dh
            tool = tool_frame.act(np.array([float(x) for x in chain.get("tool", [0, 0, 0])]))
    if payload > 0:
        model.appendBodyToJoint(last, pin.Inertia(payload, tool, np.zeros((3, 3))), pin.SE3.Identity())
    model.armature = np.array(armature)
    # the tool: at `tool` in the last D-H frame, with that frame's orientation
    model.addFrame(pin.Frame("tool", last, se3(tool_frame.rotation, tool), pin.FrameType.OP_FRAME))
    return model


def payloads(repo, chain_file):
    """0 and every payload_kg a scenario of config/ puts on this chain."""
    found = {0.0}
    for scenario in sorted((repo / "config").glob("*.toml")):
        s = tomllib.loads(scenario.read_text())
        for section in ("robot", "nominal"):
            r = s.get(section, {})
            if r.get("chain_file") and (repo / "config" / r["chain_file"]).resolve() == chain_file.resolve():
                found.add(float(s.get("robot", {}).get("payload_kg", 0.0)) if section == "robot" else 0.0)
    return sorted(found)


def ours(cadence, chain_file, payload, q, qd, qdd):
    fmt = lambda v: ",".join(repr(float(x)) for x in v)
    out = subprocess.run(
        [cadence, "model", "--chain", str(chain_file), "--payload", repr(payload),
         "--q", fmt(q), "--qd", fmt(qd), "--qdd", fmt(qdd)],
        check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main(argv):
    args = argv[1:]
    opts = {"--states": "20", "--seed": "1", "--shift-com": None}
    positional = []
    while args:
        a = args.pop(0)
        if a in opts:
            opts[a] = args.pop(0)
        else:
            positional.append(a)
    cadence, repo = positional[0], pathlib.Path(positional[1])
    states, seed = int(opts["--states"]), int(opts["--seed"])
    shift = int(opts["--shift-com"]) if opts["--shift-com"] is not None else None
    rng = np.random.default_rng(seed)
    report = {"pinocchio": pin.__version__, "tolerance": TOLERANCE, "states": states, "chains": []}
    worst = 0.0
    for chain_file in sorted((repo / "config" / "robots").glob("*.toml")):
        chain = tomllib.loads(chain_file.read_text())
        for payload in payloads(repo, chain_file):
            model = build(chain, payload, shift)
            data = model.createData()
            prismatic = [j.shortname() == "JointModelPZ" for j in model.joints[1:]]
            keys = ("M", "C_qd", "g", "tau", "tool_transform", "jacobian")
            diff = {k: 0.0 for k in keys}
            scale = {k: 0.0 for k in keys}
            tool_id = model.getFrameId("tool")
            for _ in range(states):
                n = model.nv
                q = np.array([rng.uniform(-0.5, 0.5) if p else rng.uniform(-np.pi, np.pi) for p in prismatic])
                qd, qdd = rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
                m = pin.crba(model, data, q)
                m = np.triu(m) + np.triu(m, 1).T
                g = pin.computeGeneralizedGravity(model, data, q).copy()
                cqd = pin.rnea(model, data, q, qd, np.zeros(n)).copy() - g
                tau = pin.rnea(model, data, q, qd, qdd).copy()
                pin.computeJointJacobians(model, data, q)
                pin.updateFramePlacements(model, data)
                tool_t = data.oMf[tool_id].homogeneous
                jac = pin.getFrameJacobian(model, data, tool_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                e = ours(cadence, chain_file, payload, q, qd, qdd)
                e["tool_transform"] = e["kinematics"]["tool_transform"]
                e["jacobian"] = e["kinematics"]["jacobian"]
                refs = (("M", m), ("C_qd", cqd), ("g", g), ("tau", tau),
                        ("tool_transform", tool_t), ("jacobian", jac))
                for key, ref in refs:
                    d = np.max(np.abs(np.array(e[key]) - ref))
                    diff[key] = max(diff[key], float(d))
                    scale[key] = max(scale[key], float(np.max(np.abs(ref))))
            entry = {
                "file": str(chain_file.relative_to(repo)),
                "payload_kg": payload,
                "dof": model.nv,
                "max_abs_diff": diff,
                "max_abs_value": scale,
            }
            report["chains"].append(entry)
            worst = max(worst, *diff.values())
    report["worst"] = worst
    report["passed"] = worst <= TOLERANCE
    print(json.dumps(report, indent=2))
    return 0 if report["passed"] else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
