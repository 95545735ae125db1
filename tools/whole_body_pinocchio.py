#!/usr/bin/env python3
"""Independent reference for the whole-body model: Pinocchio's dynamics of models/whole_body.toml.

    pip install pin numpy
    python3 tools/whole_body_pinocchio.py          # writes crates/motus-model/tests/data/whole_body_pinocchio.json

Builds the model of models/whole_body.toml in Pinocchio (the way the shared 7-DOF
reference, dh_chain_7dof.json, built its DH chain: Pinocchio joint j is an RZ or PZ joint
placed at frame(parent(j)); frame(j) = that joint frame * Rz(theta0) Tz(d0) Tx(a) Rx(alpha);
link j's inertia and the model's points are attached with that placement) and stores, at
random states within the joint limits, some with external point forces: tau by RNEA with
external forces, the mass matrix by CRBA, the world position of every named point and the
whole-body centre of mass. Before writing, every stored quantity is recomputed by an own
numpy implementation (DH forward kinematics, world-frame recursive Newton-Euler, mass
matrix as a sum over link Jacobians, COM as the mass-weighted mean) and the script aborts
if the two differ by more than 1e-9 (relative to max(1, |value|)).

Python is used here only to make this reference; motus does not depend on it.
"""

import argparse
import datetime
import hashlib
import json
import math
import platform
import sys
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parent.parent
SEED = 20260105
SAMPLES = 20
WITH_FORCES = 8
TOL = 1e-9


def dh(theta, d, a, alpha):
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def inertia_matrix(v):
    if len(v) == 6 and not isinstance(v[0], list):
        xx, yy, zz, xy, xz, yz = v
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], float)
    return np.array(v, float)


def read_model(path):
    spec = tomllib.loads(path.read_text())
    joints = spec["joints"]
    names = [j["name"] for j in joints]
    parent = []
    for i, j in enumerate(joints):
        p = j.get("parent", "base")
        k = -1 if p == "base" else names.index(p)
        assert k < i, "the file order must put parents first"
        parent.append(k)
    model = {
        "name": spec["name"],
        "gravity": np.array(spec.get("gravity", [0.0, 0.0, -9.81]), float),
        "names": names,
        "parent": parent,
        "kind": [j["type"] for j in joints],
        "dh": [(j.get("theta0", 0.0), j.get("d0", 0.0), j.get("a", 0.0), j.get("alpha", 0.0))
               for j in joints],
        "limits": [j.get("limits", [-math.pi, math.pi]) for j in joints],
        "mass": [], "com": [], "inertia": [],
        "points": [(p["name"], names.index(p["link"]), np.array(p.get("position", [0, 0, 0]),
                    float)) for p in spec.get("points", [])],
    }
    for j in joints:
        link = j.get("link")
        model["mass"].append(link["mass"] if link else 0.0)
        model["com"].append(np.array(link.get("com", [0, 0, 0]), float) if link else np.zeros(3))
        model["inertia"].append(inertia_matrix(link["inertia"]) if link else np.zeros((3, 3)))
    return model


# ----------------------------------------------------------------------------- Pinocchio


def build_pinocchio(m):
    pm = pin.Model()
    pm.name = m["name"]
    pm.gravity = pin.Motion(np.concatenate([m["gravity"], np.zeros(3)]))
    const = [pin.SE3(dh(*p)) for p in m["dh"]]
    ids = []
    for j, name in enumerate(m["names"]):
        p = m["parent"][j]
        parent_id = 0 if p < 0 else ids[p]
        placement = pin.SE3.Identity() if p < 0 else const[p]
        jm = pin.JointModelRZ() if m["kind"][j] == "revolute" else pin.JointModelPZ()
        jid = pm.addJoint(parent_id, jm, placement, name)
        ids.append(jid)
        if m["mass"][j] > 0.0:
            pm.appendBodyToJoint(jid, pin.Inertia(m["mass"][j], m["com"][j], m["inertia"][j]),
                                 const[j])
    return pm, ids, const


def pinocchio_sample(pm, ids, const, m, q, v, a, forces):
    data = pm.createData()
    pin.forwardKinematics(pm, data, q)
    fext = [pin.Force.Zero() for _ in range(pm.njoints)]
    for link, point, force in forces:
        jid = ids[link]
        r = const[link].act(point)  # point in the joint frame
        f = data.oMi[jid].rotation.T @ force
        fext[jid] += pin.Force(f, np.cross(r, f))
    tau = pin.rnea(pm, data, q, v, a, fext).copy()
    M = pin.crba(pm, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    pin.forwardKinematics(pm, data, q)
    points = [data.oMi[ids[link]].act(const[link].act(p)) for _, link, p in m["points"]]
    com = pin.centerOfMass(pm, data, q).copy()
    return tau, M, np.array(points), com


# ----------------------------------------------------------------------------- numpy


def numpy_sample(m, q, v, a, forces):
    """World-frame Newton-Euler, Jacobian-sum mass matrix, DH forward kinematics."""
    n = len(q)
    R, o = [None] * n, [None] * n
    for j in range(n):
        th, d, aa, al = m["dh"][j]
        if m["kind"][j] == "revolute":
            T = dh(th + q[j], d, aa, al)
        else:
            T = dh(th, d + q[j], aa, al)
        P = np.eye(4) if m["parent"][j] < 0 else np.block(
            [[R[m["parent"][j]], o[m["parent"][j]][:, None]], [np.zeros((1, 3)), np.ones((1, 1))]])
        W = P @ T
        R[j], o[j] = W[:3, :3], W[:3, 3]

    def axis(j):
        p = m["parent"][j]
        return (np.array([0.0, 0.0, 1.0]), np.zeros(3)) if p < 0 else (R[p][:, 2], o[p])

    g = m["gravity"]
    w, al, acc = [None] * n, [None] * n, [None] * n  # angular vel., angular acc., origin acc.
    vel = [None] * n
    for j in range(n):
        p = m["parent"][j]
        wp, alp = (np.zeros(3), np.zeros(3)) if p < 0 else (w[p], al[p])
        vp, ap = (np.zeros(3), np.zeros(3)) if p < 0 else (vel[p], acc[p])
        z, op = axis(j)
        r = o[j] - op
        if m["kind"][j] == "revolute":
            w[j] = wp + z * v[j]
            al[j] = alp + z * a[j] + np.cross(wp, z * v[j])
            vel[j] = vp + np.cross(w[j], r)
            acc[j] = ap + np.cross(al[j], r) + np.cross(w[j], np.cross(w[j], r))
        else:
            w[j], al[j] = wp, alp
            vel[j] = vp + np.cross(wp, r) + z * v[j]
            acc[j] = (ap + np.cross(alp, r) + np.cross(wp, np.cross(wp, r))
                      + 2 * np.cross(wp, z * v[j]) + z * a[j])
    # wrench of each link about the world origin: (force, moment)
    F = [np.zeros(3) for _ in range(n)]
    N = [np.zeros(3) for _ in range(n)]
    for j in range(n):
        if m["mass"][j] > 0:
            c = o[j] + R[j] @ m["com"][j]
            rc = c - o[j]
            ac = acc[j] + np.cross(al[j], rc) + np.cross(w[j], np.cross(w[j], rc))
            Iw = R[j] @ m["inertia"][j] @ R[j].T
            f = m["mass"][j] * (ac - g)
            nc = Iw @ al[j] + np.cross(w[j], Iw @ w[j])
            F[j] += f
            N[j] += nc + np.cross(c, f)
    for link, point, force in forces:
        x = o[link] + R[link] @ point
        F[link] -= force
        N[link] -= np.cross(x, force)
    tau = np.zeros(n)
    for j in reversed(range(n)):
        z, op = axis(j)
        if m["kind"][j] == "revolute":
            tau[j] = z @ (N[j] - np.cross(op, F[j]))
        else:
            tau[j] = z @ F[j]
        p = m["parent"][j]
        if p >= 0:
            F[p] += F[j]
            N[p] += N[j]
    # mass matrix as the sum over links of their Jacobians
    M = np.zeros((n, n))
    anc = []
    for j in range(n):
        chain, k = [], j
        while k >= 0:
            chain.append(k)
            k = m["parent"][k]
        anc.append(chain)
    for j in range(n):
        if m["mass"][j] == 0:
            continue
        c = o[j] + R[j] @ m["com"][j]
        Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
        for k in anc[j]:
            z, op = axis(k)
            if m["kind"][k] == "revolute":
                Jv[:, k], Jw[:, k] = np.cross(z, c - op), z
            else:
                Jv[:, k] = z
        Iw = R[j] @ m["inertia"][j] @ R[j].T
        M += m["mass"][j] * Jv.T @ Jv + Jw.T @ Iw @ Jw
    points = np.array([o[link] + R[link] @ p for _, link, p in m["points"]])
    total = sum(m["mass"])
    com = sum(m["mass"][j] * (o[j] + R[j] @ m["com"][j]) for j in range(n)) / total
    return tau, M, points, com


def worst(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="models/whole_body.toml")
    ap.add_argument("--output", default="crates/motus-model/tests/data/whole_body_pinocchio.json")
    args = ap.parse_args()
    model_path = ROOT / args.model
    m = read_model(model_path)
    pm, ids, const = build_pinocchio(m)
    n = len(m["names"])
    assert pm.nq == n and pm.nv == n
    rng = np.random.default_rng(SEED)
    point_names = [p[0] for p in m["points"]]
    samples, errors = [], {"tau": 0.0, "M": 0.0, "points": 0.0, "com": 0.0}
    for i in range(SAMPLES):
        q = np.array([rng.uniform(max(lo, -1.0), min(hi, 1.0)) if k == "prismatic"
                      else rng.uniform(lo, hi) for (lo, hi), k in zip(m["limits"], m["kind"])])
        v = rng.uniform(-1.5, 1.5, n)
        a = rng.uniform(-3.0, 3.0, n)
        forces = []
        if i >= SAMPLES - WITH_FORCES:
            # ground reactions under both feet and a load in the right hand
            for pname in ["r_heel", "r_mt1", "l_heel", "l_mt5"]:
                _, link, p = m["points"][point_names.index(pname)]
                forces.append((link, p, rng.uniform([-60, -40, 150], [60, 40, 450])))
            _, link, p = m["points"][point_names.index("r_hand")]
            forces.append((link, p, rng.uniform([-20, -20, -120], [20, 20, -40])))
        tau, M, pts, com = pinocchio_sample(pm, ids, const, m, q, v, a, forces)
        tau2, M2, pts2, com2 = numpy_sample(m, q, v, a, forces)
        for key, x, y in [("tau", tau2, tau), ("M", M2, M), ("points", pts2, pts),
                          ("com", com2, com)]:
            errors[key] = max(errors[key], worst(x, y))
        samples.append({
            "id": i,
            "group": "external_force" if forces else "no_external_force",
            "q": q.tolist(), "qd": v.tolist(), "qdd": a.tolist(),
            "external_forces": [{"link": int(link), "link_name": m["names"][link],
                                 "point": p.tolist(), "force": f.tolist()}
                                for link, p, f in forces],
            "tau": tau.tolist(),
            "M_lower": [float(M[r, c]) for r in range(n) for c in range(r + 1)],
            "points": pts.tolist(),
            "com": com.tolist(),
        })
    bad = {k: e for k, e in errors.items() if e > TOL}
    if bad:
        sys.exit(f"Pinocchio and the numpy implementation disagree: {bad}")
    out = {
        "description": (f"{m['name']} ({n} DOF, {args.model}): Pinocchio inverse dynamics, mass "
                        f"matrix, point positions and centre of mass at {SAMPLES} random states "
                        f"within the joint limits, the last {WITH_FORCES} with external point "
                        "forces (ground reactions under both feet, a load in the right hand)."),
        "file_kind": "inverse_dynamics",
        "provenance": {
            "generator": "tools/whole_body_pinocchio.py",
            "regenerate": "pip install pin numpy; python3 tools/whole_body_pinocchio.py",
            "tool_versions": {"pin": pin.__version__, "numpy": np.__version__,
                              "python": platform.python_version()},
            "model_file": args.model,
            "model_file_sha256": hashlib.sha256(model_path.read_bytes()).hexdigest(),
            "reference_tool": (
                "Pinocchio (rnea with external forces, crba, forwardKinematics, centerOfMass), "
                "model built programmatically from the model file's DH table as in "
                "dh_chain_7dof.json: Pinocchio joint j is an RZ/PZ joint placed at "
                "frame(parent(j)); frame(j) = that joint frame * Rz(theta0_j) Tz(d0_j) "
                "Tx(a_j) Rx(alpha_j); link inertias and points attached with that placement."),
            "cross_checks": (
                "Every stored quantity was recomputed by an own numpy implementation (DH "
                "forward kinematics, world-frame recursive Newton-Euler with external forces, "
                "mass matrix as sum_i m_i Jv_i^T Jv_i + Jw_i^T I_i Jw_i, COM as the "
                "mass-weighted mean of the link COMs); 'cross_check_max_rel_error' is the worst "
                "|numpy - pinocchio| / max(1, |pinocchio|) per quantity; the generator aborts "
                f"above {TOL}."),
            "numpy_seed": SEED,
            "created_utc": datetime.datetime.now(datetime.timezone.utc).strftime(
                "%Y-%m-%dT%H:%M:%SZ"),
        },
        "conventions": {
            "indexing": "0-based, joints in the model file's order (parents first); vectors q, "
                        "qd, qdd, tau are ordered like the model's joints.",
            "dh": "T_j = Rz(theta_j) Tz(d_j) Tx(a_j) Rx(alpha_j) maps frame(j) coordinates to "
                  "frame(parent(j)); revolute: theta = theta0 + q; prismatic: d = d0 + q; joint j "
                  "moves about/along z of its parent's frame; link j is fixed to frame(j).",
            "equation_of_motion": "tau = M(q) qdd + V(q, qd) + G(q) - sum_k J_k(q)^T F_k "
                                  "(the model has no stiffness); gravity = the model's "
                                  "gravity vector (0, 0, -9.81), world +z up.",
            "force_sign": "each external force F_k (world coordinates, N) acts ON link 'link' at "
                          "'point' (frame(link) coordinates, m); tau is the generalized force "
                          "the joints must supply while F acts on the body.",
            "matrices": "M_lower is the lower triangle of the symmetric mass matrix, row-major: "
                        "M[r][c] for r = 0..n-1, c = 0..r.",
            "points": "points[i] is the world position of the model's i-th named point "
                      "(model order), m; com is the whole-body centre of mass, m.",
            "units": "SI: m, kg, s, rad, N, N m.",
            "floats": "IEEE doubles written with Python's shortest round-trip repr.",
        },
        "model": {"name": m["name"], "n": n, "joints": m["names"], "points": point_names},
        "samples": samples,
        "cross_check_max_rel_error": errors,
        "tolerance": TOL,
        "tolerance_rule": "|motus - reference| <= tolerance * max(1, |reference|)",
    }
    path = ROOT / args.output
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.output}; numpy vs Pinocchio: {errors}")


if __name__ == "__main__":
    main()
