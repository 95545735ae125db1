#!/usr/bin/env python3
"""Generates the built-in whole-body models and their OpenSim coordinate mappings.

    python3 tools/whole_body_model.py            # writes the four files below
    python3 tools/whole_body_model.py --check    # fails if a file differs from what it would write

writes, from the numbers in this file alone (numpy is the only dependency):

    models/whole_body.toml                 male, de Leva (1996) Table 4, 1.741 m / 73.0 kg
    models/whole_body_female.toml          female, de Leva (1996) Table 4, 1.735 m / 61.9 kg
    models/whole_body.opensim.toml         OpenSim (LaiUhlrich2022) coordinates -> whole_body
    models/whole_body_female.opensim.toml  the same for whole_body_female

Every joint is given by its frame at q = 0 in world coordinates (axes and origin); the
Denavit-Hartenberg parameters are solved from consecutive frames and checked, the forward
kinematics of the written parameters is recomputed, and the link data (given in world
coordinates at q = 0) are expressed in those frames. For the male model the neck and arms
are checked against models/upper_body.toml at q = 0 (same axes, origins, masses, centres
of mass and inertias, shifted by the pelvis height), so that the two built-ins describe the
same upper body. The sources and estimates are in SOURCES below and in the files' headers.
"""

import argparse
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PI = math.pi
HALF_PI = math.pi / 2

X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])
MIRROR = np.diag([1.0, -1.0, 1.0])

# ----------------------------------------------------------------------------- sources

# de Leva (1996), Table 4: (mass %, COM % from the first landmark, r_sag %, r_trans %,
# r_long %, length mm), female and male. Head = VERT-CERV (head + neck); shank = KJC-LMAL.
DE_LEVA = {
    "female": {
        "stature": 1.735, "mass": 61.9,
        "head": (6.68, 48.41, 27.1, 29.5, 26.1, 243.7),
        "upper_trunk": (15.45, 20.77, 74.6, 50.2, 71.8, 142.5),
        "middle_trunk": (14.65, 45.12, 43.3, 35.4, 41.5, 205.3),
        "lower_trunk": (12.47, 49.20, 43.3, 40.2, 44.4, 181.5),
        "upper_arm": (2.55, 57.54, 27.8, 26.0, 14.8, 275.1),
        "forearm": (1.38, 45.59, 26.1, 25.7, 9.4, 264.3),
        "hand": (0.56, 74.74, 53.1, 45.4, 33.5, 78.0),
        "thigh": (14.78, 36.12, 36.9, 36.4, 16.2, 368.5),
        "shank": (4.81, 44.16, 27.1, 26.7, 9.3, 432.3),
        "foot": (1.29, 40.14, 29.9, 27.9, 13.9, 228.3),
    },
    "male": {
        "stature": 1.741, "mass": 73.0,
        "head": (6.94, 50.02, 30.3, 31.5, 26.1, 242.9),
        "upper_trunk": (15.96, 29.99, 71.6, 45.4, 65.9, 170.7),
        "middle_trunk": (16.33, 45.02, 48.2, 38.3, 46.8, 215.5),
        "lower_trunk": (11.17, 61.15, 61.5, 55.1, 58.7, 145.7),
        "upper_arm": (2.71, 57.72, 28.5, 26.9, 15.8, 281.7),
        "forearm": (1.62, 45.74, 27.6, 26.5, 12.1, 268.9),
        "hand": (0.61, 79.00, 62.8, 51.3, 40.1, 86.2),
        "thigh": (14.16, 40.95, 32.9, 32.9, 14.9, 422.2),
        "shank": (4.33, 44.59, 25.5, 24.9, 10.3, 434.0),
        "foot": (1.37, 44.15, 25.7, 24.5, 12.4, 258.1),
    },
}
# Wrist joint centre to the tip of the middle finger (WJC-DA3), mm: male 187.9 (de Leva);
# female: the male ratio WJC-DA3 / WJC-MET3 times the female hand (estimate).
FINGER = {"male": 187.9, "female": 187.9 / 86.2 * 78.0}
# LaiUhlrich2022 (OpenCap's model; Rajagopal et al. 2016 lineage), generic, unscaled: hip
# joint centres at (-0.056276, -0.07849, +-0.07726) m in its pelvis frame (x forward, y up,
# z right), i.e. 0.07726 m either side of the mid-plane, 0.07849 m below and 0.056276 m
# behind its pelvis origin; the toes are 0.2166 kg of its talus + calcaneus + toes 1.5666 kg.
OS_HIP = np.array([-0.056276, -0.07849, 0.07726])
TOES_FRACTION = 0.2166 / (0.1 + 1.25 + 0.2166)
# Female / male isometric strength (Miller et al. 1993, Eur J Appl Physiol 66:254-262:
# women 52 % (upper body) and 66 % (lower body) as strong as men).
FEMALE_STRENGTH = {"upper": 0.52, "lower": 0.66}


def deg(lo, hi):
    return (math.radians(lo), math.radians(hi))


# ----------------------------------------------------------------------------- DH algebra


def dh_matrix(theta, d, a, alpha):
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def snap_angle(x):
    """Exact multiples of pi/2 where the solved angle is within rounding of one."""
    for k in (-2, -1, 0, 1, 2):
        if abs(x - k * HALF_PI) < 1e-12:
            return {-2: -PI, -1: -HALF_PI, 0: 0.0, 1: HALF_PI, 2: PI}[k]
    return x


def snap_length(x):
    return 0.0 if abs(x) < 1e-13 else round(x, 12)


def solve_dh(parent, frame):
    """theta0, d0, a, alpha taking 4x4 frame `parent` to 4x4 `frame` (world, q = 0)."""
    xp, yp, zp, op = parent[:3, 0], parent[:3, 1], parent[:3, 2], parent[:3, 3]
    x, z, o = frame[:3, 0], frame[:3, 2], frame[:3, 3]
    assert abs(x @ zp) < 1e-12, "the frame's x axis must be normal to the parent's z axis"
    assert abs(x @ z) < 1e-12
    theta0 = snap_angle(math.atan2(x @ yp, x @ xp))
    alpha = snap_angle(math.atan2(np.cross(zp, z) @ x, zp @ z))
    d0 = snap_length((o - op) @ zp)
    a = snap_length((o - op) @ x)
    rest = (o - op) - d0 * zp - a * x
    assert np.linalg.norm(rest) < 1e-9, f"origin not reachable by a DH step: {rest}"
    return theta0, d0, a, alpha


def frame_of(x, z, o):
    x, z = np.asarray(x, float), np.asarray(z, float)
    x, z = x / np.linalg.norm(x), z / np.linalg.norm(z)
    f = np.eye(4)
    f[:3, 0], f[:3, 1], f[:3, 2], f[:3, 3] = x, np.cross(z, x), z, o
    return f


def mirror_frame(f):
    """The left-side twin of a right-side frame: origin y -> -y; axes as axial vectors."""
    g = np.eye(4)
    g[:3, :3] = -MIRROR @ f[:3, :3]
    g[:3, 3] = MIRROR @ f[:3, 3]
    return g


def mirror_point(p):
    return MIRROR @ np.asarray(p, float)


def principal(mass, radii, length, axes=(0, 1, 2)):
    """World inertia about the COM, I = m (r L)^2 about the world axes `axes` (for r_sag,
    r_trans, r_long)."""
    i = np.zeros((3, 3))
    for r, ax in zip(radii, axes):
        i[ax, ax] = mass * (r * length) ** 2
    return i


# ----------------------------------------------------------------------------- model


class Joint:
    def __init__(self, name, kind, parent, frame, doc, limits, vel, torque=None,
                 q_natural=0.0, actuated=True, link=None, group=None):
        self.name, self.kind, self.parent, self.frame = name, kind, parent, frame
        self.doc, self.limits, self.vel, self.torque = doc, limits, vel, torque
        self.q_natural, self.actuated, self.link, self.group = q_natural, actuated, link, group


class Link:
    def __init__(self, label, mass, com, inertia, shapes=()):
        self.label, self.mass = label, mass
        self.com, self.inertia = np.asarray(com, float), np.asarray(inertia, float)
        self.shapes = list(shapes)  # ("capsule", a, b, r) or ("sphere", c, r), world


class Body:
    """Collects joints (frames at q = 0), points and collision pairs."""

    def __init__(self):
        self.joints, self.points, self.pairs = [], [], []

    def frame(self, name):
        if name == "base":
            return np.eye(4)
        return next(j.frame for j in self.joints if j.name == name)

    def add(self, j):
        self.joints.append(j)
        return j

    def point(self, name, link, world, doc):
        self.points.append((name, link, np.asarray(world, float), doc))


def build(sex):
    t = DE_LEVA[sex]
    H, BM = t["stature"], t["mass"]
    total = sum(v[0] for k, v in t.items() if k in ("head", "upper_trunk", "middle_trunk",
                                                      "lower_trunk")) \
        + 2 * sum(t[k][0] for k in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot"))
    norm = 100.0 / total  # de Leva's female percentages add up to 99.99

    def seg(name):
        m, com, rs, rt, rl, length = t[name]
        return dict(mass=m * norm / 100.0 * BM, com=com / 100.0, r=(rs / 100.0, rt / 100.0,
                    rl / 100.0), L=length / 1000.0)

    male = sex == "male"
    k = H / 1.741  # female estimates scaled from the male ones by stature
    head, upt, mpt, lpt = seg("head"), seg("upper_trunk"), seg("middle_trunk"), seg("lower_trunk")
    uarm, farm, hand = seg("upper_arm"), seg("forearm"), seg("hand")
    thigh, shank, foot = seg("thigh"), seg("shank"), seg("foot")

    # ---- vertical geometry at q = 0 (heights above the floor, then above MIDH)
    h_ankle = 0.039 * H
    h = h_ankle + shank["L"] + thigh["L"]  # MIDH above the floor
    trunk_len = upt["L"] + mpt["L"] + lpt["L"]
    if male:
        # models/upper_body.toml's numbers, rounded as there.
        supr, f = 0.500, 0.500 / trunk_len
        omph, xyph = f * lpt["L"], f * (lpt["L"] + mpt["L"])  # 0.137, 0.340
        l5s1, t12, t6, c7 = 0.100, 0.260, 0.400, 0.575
        biacromial = 0.400
        gh_drop, gh_in = 0.07, 0.02
        vertex = c7 + head["L"]
    else:
        f = min(1.0, (0.818 * H - h) / trunk_len)
        supr = f * trunk_len
        omph = f * lpt["L"]
        xyph = f * (lpt["L"] + mpt["L"])
        vertex = H - h
        c7 = vertex - head["L"]
        l5s1, t12, t6 = (v * c7 / 0.575 for v in (0.100, 0.260, 0.400))
        biacromial = 0.225 * H
        gh_drop, gh_in = 0.17 * biacromial, 0.02 * k
    sc_y, sc_z = 0.025 * k, supr - 0.01 * k
    sh_y, sh_z = biacromial / 2 - gh_in, supr - gh_drop
    el_z = sh_z - uarm["L"]
    wr_z = el_z - farm["L"]
    hip_y = OS_HIP[2] * (1.0 if male else k)
    os_origin = -OS_HIP[[0, 2, 1]] * np.array([1.0, 0.0, 1.0]) * (1.0 if male else k)
    # (OpenSim pelvis origin relative to MIDH in motus world axes: x = x_os, z = y_os.)

    # Foot landmarks (x from the ankle joint centre along the foot, y lateral > 0 as a
    # right-foot offset towards -y, z above the floor). Fractions of de Leva's HEEL-TTIP.
    Lf = foot["L"]
    x_pternion = -0.31 * Lf
    x_heel = x_pternion + 0.06 * Lf
    x_mt1, y_mt1 = x_pternion + 0.726 * Lf, 0.10 * Lf  # medial
    x_mt5, y_mt5 = x_pternion + 0.63 * Lf, 0.20 * Lf  # lateral
    x_tip = x_pternion + Lf
    z_mt = 0.09 * Lf
    # MTP axis: through the centres of the 1st and 5th metatarsal heads; it crosses the
    # foot's long axis at x_mtp.
    x_mtp = x_mt5 + (x_mt1 - x_mt5) * y_mt5 / (y_mt5 + y_mt1)

    world = {"h": h, "h_ankle": h_ankle, "supr": supr, "f": f, "omph": omph, "xyph": xyph,
             "l5s1": l5s1, "t12": t12, "t6": t6, "c7": c7, "vertex": vertex,
             "biacromial": biacromial, "sh": (sh_y, sh_z), "el_z": el_z, "wr_z": wr_z,
             "hip_y": hip_y, "foot": dict(pternion=x_pternion, heel=x_heel, mt1=(x_mt1, y_mt1),
             mt5=(x_mt5, y_mt5), tip=x_tip, z_mt=z_mt, mtp=x_mtp), "os_origin": os_origin,
             "norm": norm, "H": H, "BM": BM, "k": k}

    def up(z):  # a height above MIDH as a world point on the plumb line
        return np.array([0.0, 0.0, h + z])

    def strength(part, lo, hi):
        if male:
            return (float(lo), float(hi))
        s = FEMALE_STRENGTH[part]
        return (round(lo * s, 1), round(hi * s, 1))

    b = Body()
    O = up(0.0)

    # ---- floating base: three prismatic, then three revolute joints, all unactuated
    fb_doc = ("Floating base, unactuated (no actuator: the ground and the rest of the body move "
              "it). ")
    b.add(Joint("pelvis_z", "prismatic", "base", frame_of(X, Y, O),
                fb_doc + f"Vertical translation of the pelvis (MIDH) along world +z; q = 0 at "
                f"the standing height {h:.4f} m, + = up.",
                (-0.9 * h, 0.5 * h), 5.0, actuated=False, group="float"))
    b.add(Joint("pelvis_y", "prismatic", "pelvis_z", frame_of(Z, X, O),
                fb_doc + "Lateral translation of the pelvis along world +y; + = to the left.",
                (-10.0, 10.0), 10.0, actuated=False, group="float"))
    b.add(Joint("pelvis_x", "prismatic", "pelvis_y", frame_of(Z, -Y, O),
                fb_doc + "Forward translation of the pelvis along world +x; + = forward.",
                (-10.0, 10.0), 10.0, actuated=False, group="float"))
    b.add(Joint("pelvis_tilt", "revolute", "pelvis_x", frame_of(Z, X, O),
                fb_doc + "Pelvis tilt about the medio-lateral axis through MIDH (world -y, to the "
                "right); + = posterior tilt (the pelvis and trunk rotate backward), OpenSim's "
                "pelvis_tilt.", deg(-90, 90), 8.0, actuated=False, group="float"))
    b.add(Joint("pelvis_list", "revolute", "pelvis_tilt", frame_of(Y, Z, O),
                fb_doc + "Pelvis list about the tilted anterior axis (world +x at q = 0); + = the "
                "pelvis lists to the right (its left side rises), OpenSim's pelvis_list. Limit "
                "60 deg: at 90 deg the tilt and rotation axes would line up (gimbal lock).",
                deg(-60, 60), 8.0, actuated=False, group="float"))
    lt = lpt
    lt_com = up(omph * (1 - lt["com"]))
    pelvis_caps = [("capsule", up(0.06) + [0, -0.05 * k, 0], up(0.06) + [0, 0.05 * k, 0],
                    0.09 * (1.0 if male else 0.95))]
    b.add(Joint("pelvis_rotation", "revolute", "pelvis_list", frame_of(X, -Y, O),
                fb_doc + "Pelvis axial rotation about the pelvis's long axis (world +z at q = 0); "
                "+ = turning to the left, OpenSim's pelvis_rotation. frame(pelvis_rotation) is "
                "the pelvis frame: origin MIDH, z axis the line through both hip joint centres "
                "(world -y at q = 0), x forward.",
                (-PI, PI), 8.0, actuated=False, group="float",
                link=Link("lower trunk (LPT, OMPH-MIDH) = pelvis", lt["mass"], lt_com,
                          principal(lt["mass"], lt["r"], lt["L"]), pelvis_caps)))

    # ---- legs (right side; the left side is its mirror image)
    def leg(side):
        s = "r" if side == "right" else "l"
        mp = (lambda p: np.asarray(p, float)) if side == "right" else mirror_point
        hip = np.array([0.0, -hip_y, h])
        knee = np.array([0.0, -hip_y, h - thigh["L"]])
        ankle = np.array([0.0, -hip_y, h_ankle])
        fy = -hip_y
        mt1 = np.array([x_mt1, fy + y_mt1, z_mt])
        mt5 = np.array([x_mt5, fy - y_mt5, z_mt])
        axis_mtp = (mt1 - mt5) / np.linalg.norm(mt1 - mt5)
        mtp = np.array([x_mtp, fy, z_mt])
        tip = np.array([x_tip, fy, 0.0])
        r_leg = 1.0 if male else 0.95
        th = thigh
        th_link = Link("thigh", th["mass"], hip + (knee - hip) * th["com"],
                       principal(th["mass"], th["r"], th["L"]),
                       [("capsule", hip + [0, 0, -0.08 * k], knee, 0.07 * r_leg)])
        sh_link = Link("shank", shank["mass"], knee + (ankle - knee) * shank["com"],
                       principal(shank["mass"], shank["r"], shank["L"]),
                       [("capsule", knee, ankle, 0.045 * r_leg)])
        # Foot: de Leva's foot, split into the foot proper (hindfoot + midfoot, with the
        # metatarsals) and the toes, so that mass, COM and inertia add up to de Leva's.
        m_f = foot["mass"]
        c_f = np.array([x_pternion + foot["com"] * Lf, fy, 0.45 * h_ankle])
        # foot axes: long = x, transverse = y, sagittal (in the sagittal plane, normal to
        # the long axis) = z
        i_f = principal(m_f, foot["r"], Lf, axes=(2, 1, 0))
        m_t = TOES_FRACTION * m_f
        c_t = np.array([(x_mtp + x_tip) / 2, fy, 0.5 * z_mt])
        lt_, wt, ht = x_tip - x_mtp, 0.40 * Lf, 2 * 0.5 * z_mt
        i_t = m_t / 12 * np.diag([wt ** 2 + ht ** 2, lt_ ** 2 + ht ** 2, lt_ ** 2 + wt ** 2])
        m_h = m_f - m_t
        c_h = (m_f * c_f - m_t * c_t) / m_h

        def shift(m, r):  # parallel-axis term of a point mass m at offset r
            return m * (r @ r * np.eye(3) - np.outer(r, r))
        i_h = i_f - (i_t + shift(m_t, c_t - c_f)) - shift(m_h, c_h - c_f)
        r_foot = 0.03 * (1.0 if male else 0.95)
        foot_link = Link("foot (hindfoot + midfoot)", m_h, c_h, i_h,
                         [("capsule", np.array([x_pternion + r_foot, fy, r_foot]),
                           np.array([x_mtp, fy, r_foot]), r_foot)])
        r_toe = 0.012 * (1.0 if male else 0.95)
        toes_link = Link("toes", m_t, c_t, i_t,
                         [("capsule", np.array([x_mtp, fy, r_toe]),
                           np.array([x_tip - r_toe, fy, r_toe]), r_toe)])
        if side == "left":
            for ln in (th_link, sh_link, foot_link, toes_link):
                ln.com = mirror_point(ln.com)
                ln.inertia = MIRROR @ ln.inertia @ MIRROR
                ln.shapes = [(sh[0],) + tuple(mirror_point(p) for p in sh[1:-1]) + (sh[-1],)
                             for sh in ln.shapes]
        R = side == "right"
        # Right-side frames (world, q = 0): x, z, origin
        frames = {
            "hip_flexion": frame_of(-Z, X, hip),
            "hip_adduction": frame_of(Y, Z, hip),
            "hip_rotation": frame_of(X, Y, knee),
            "knee_flexion": frame_of(-Z, -Y, ankle),
            "ankle_dorsiflexion": frame_of(Z, X, ankle),
            "subtalar_inversion": frame_of(Z, axis_mtp, mtp),
            "mtp_flexion": frame_of(Z, X, mtp),
        }
        t_ = lambda part, lo, hi: strength(part, lo, hi)  # noqa: E731
        docs = {
            "hip_flexion": "Hip flexion about the medio-lateral axis through both hip joint "
                           "centres (the pelvis frame's z axis, world -y at q = 0); + = flexion "
                           "(thigh forward), - = extension; OpenSim's hip_flexion.",
            "hip_adduction": "Hip adduction about the anterior axis through the hip joint centre "
                             f"(world {'+' if R else '-'}x at q = 0); + = adduction (thigh "
                             "towards the mid-line), - = abduction; OpenSim's hip_adduction. "
                             "Limits 45 / 30 deg keep it far from 90 deg (gimbal lock).",
            "hip_rotation": "Hip axial rotation about the thigh's long axis through the hip joint "
                            f"centre (world {'+' if R else '-'}z at q = 0); + = internal "
                            "(medial) rotation; OpenSim's hip_rotation.",
            "knee_flexion": "Knee flexion about the medio-lateral knee axis (world +y at q = 0, "
                            "both sides); + = flexion (shank backward), 0 = straight, - = "
                            "hyperextension; OpenSim's knee_angle.",
            "ankle_dorsiflexion": "Ankle (talocrural) dorsiflexion about the medio-lateral axis "
                                  "through the ankle joint centre (world -y at q = 0, both "
                                  "sides); + = dorsiflexion (toes up), - = plantarflexion; "
                                  "OpenSim's ankle_angle. Massless talus frame.",
            "subtalar_inversion": "Subtalar inversion about the foot's long axis through the "
                                  f"ankle joint centre (world {'+' if R else '-'}x at q = 0; "
                                  "horizontal, where the anatomical and OpenSim axes rise about "
                                  "40 deg forward); + = inversion (sole turns medially), - = "
                                  "eversion; OpenSim's subtalar_angle.",
            "mtp_flexion": "Metatarsophalangeal flexion of the toes about the oblique axis through "
                           "the 1st and 5th metatarsal heads (horizontal at q = 0, "
                           f"{math.degrees(math.atan2(axis_mtp[0], abs(axis_mtp[1]))):.1f} deg "
                           "from the medio-lateral line, medial end forward); + = flexion (toes "
                           "down), - = extension (toes up); OpenSim's mtp_angle (LaiUhlrich2022 "
                           "sense).",
        }
        spec = [
            ("hip_flexion", "pelvis_rotation", deg(-30, 120), 10.0, t_("lower", -260, 170), None),
            ("hip_adduction", f"{s}_hip_flexion", deg(-45, 30), 10.0, t_("lower", -150, 150),
             None),
            ("hip_rotation", f"{s}_hip_adduction", deg(-45, 45), 10.0, t_("lower", -60, 70),
             th_link),
            ("knee_flexion", f"{s}_hip_rotation", deg(-5, 135), 12.0, t_("lower", -260, 140),
             sh_link),
            ("ankle_dorsiflexion", f"{s}_knee_flexion", deg(-50, 30), 12.0,
             t_("lower", -180, 45), None),
            ("subtalar_inversion", f"{s}_ankle_dorsiflexion", deg(-25, 35), 8.0,
             t_("lower", -30, 40), foot_link),
            ("mtp_flexion", f"{s}_subtalar_inversion", deg(-70, 45), 12.0, t_("lower", -10, 20),
             toes_link),
        ]
        for name, parent, lim, vel, tq, link in spec:
            fr = frames[name] if R else mirror_frame(frames[name])
            b.add(Joint(f"{s}_{name}", "revolute", parent, fr, docs[name], lim, vel, tq,
                        link=link, group="leg"))
        side_word = "right" if R else "left"
        b.point(f"{s}_hip", "pelvis_rotation", mp(hip), f"{side_word} hip joint centre (HJC)")
        b.point(f"{s}_knee", f"{s}_hip_rotation", mp(knee), f"{side_word} knee joint centre (KJC)")
        b.point(f"{s}_ankle", f"{s}_knee_flexion", mp(ankle),
                f"{side_word} ankle joint centre (at the lateral malleolus height, 0.039 H)")
        b.point(f"{s}_mtp", f"{s}_subtalar_inversion", mp(mtp),
                f"{side_word} toe (MTP) joint centre: where the MTP axis crosses the foot's long "
                "axis")
        b.point(f"{s}_heel", f"{s}_subtalar_inversion", mp([x_heel, fy, 0.0]),
                f"{side_word} heel contact point on the sole, 0.06 x foot length in front of the "
                "back of the heel (pternion)")
        b.point(f"{s}_mt1", f"{s}_subtalar_inversion", mp([x_mt1, fy + y_mt1, 0.0]),
                f"{side_word} first metatarsal head, on the sole below its centre")
        b.point(f"{s}_mt5", f"{s}_subtalar_inversion", mp([x_mt5, fy - y_mt5, 0.0]),
                f"{side_word} fifth metatarsal head, on the sole below its centre")
        b.point(f"{s}_toe_tip", f"{s}_mtp_flexion", mp(tip),
                f"{side_word} toe tip (acropodion, TTIP), on the sole line")

    leg("right")
    leg("left")

    # ---- lumbar group: extension about the hip axis, bending and rotation through L5/S1
    L5 = up(l5s1)
    up_t = lambda part, lo, hi: strength(part, lo, hi)  # noqa: E731
    b.add(Joint("lumbar_extension", "revolute", "pelvis_rotation", frame_of(Z, X, L5),
                "Lumbar extension about the medio-lateral axis of the pelvis frame - the line "
                f"through both hip joint centres, {l5s1:.4f} m below L5/S1 (the DH tree lets all "
                "children of the pelvis frame turn only about its z axis; see the header); + = "
                "extension (trunk backward), - = flexion; OpenSim's lumbar_extension.",
                deg(-50, 15), 3.0, up_t("lower", -150, 250), group="spine"))
    b.add(Joint("lumbar_bending", "revolute", "lumbar_extension", frame_of(Y, Z, L5),
                "Lumbar lateral bending about the anterior axis through L5/S1 (world +x at q = "
                "0); + = bending to the right; OpenSim's lumbar_bending.",
                deg(-15, 15), 3.0, up_t("lower", -150, 150), group="spine"))
    b.add(Joint("lumbar_rotation", "revolute", "lumbar_bending", frame_of(X, Y, up(t12)),
                "Lumbar axial rotation about the trunk's long axis through L5/S1 (world +z at q = "
                "0); + = turning to the left; OpenSim's lumbar_rotation. Massless frame.",
                deg(-10, 10), 3.0, up_t("lower", -80, 80), group="spine"))
    # ---- thoracic groups, in OpenSim's order (flexion, bending, rotation)
    mt_com = up(omph + (xyph - omph) * (1 - mpt["com"]))
    caps = lambda zc, dy, r: [("capsule", up(zc) + [0, -dy, 0], up(zc) + [0, dy, 0], r)]  # noqa
    gr = 1.0 if male else 0.95
    # The lower thoracic group has no axial rotation: the lumbar group carries no mass (the
    # lower trunk is the pelvis), and two 3-DOF groups with only massless frames between
    # them have one redundant DOF (the rotation about the line through their centres: a
    # singular mass matrix). Its 20 deg go to the upper thoracic group.
    J = up(t12)
    b.add(Joint("thoracic_flexion", "revolute", "lumbar_rotation", frame_of(Z, X, J),
                "Lower thoracic spine (T12/L1): flexion about the medio-lateral axis (world +y "
                "at q = 0); + = forward bending (flexion), - = extension.", deg(-5, 20), 3.0,
                up_t("lower", -200, 120), group="spine"))
    b.add(Joint("thoracic_lateral_bending", "revolute", "thoracic_flexion",
                frame_of(Z, Y, up(t6)),
                "Lower thoracic spine (T12/L1): lateral bending about the anterior axis (world "
                "+x at q = 0); + = bending to the right. No axial rotation at T12/L1 (see the "
                "header).", deg(-10, 10), 3.0, up_t("lower", -120, 120), group="spine",
                link=Link("middle trunk (MPT, XYPH-OMPH)", mpt["mass"], mt_com,
                          principal(mpt["mass"], mpt["r"], mpt["L"]),
                          caps(0.245 if male else (omph + xyph) / 2 + 0.0065, 0.05 * k,
                               0.11 * gr))))
    J = up(t6)
    b.add(Joint("upper_thoracic_flexion", "revolute", "thoracic_lateral_bending",
                frame_of(Z, X, J),
                "Upper thoracic spine (T6/T7): flexion about the medio-lateral axis (world +y "
                "at q = 0); + = forward bending (flexion), - = extension.", deg(-5, 10), 3.0,
                up_t("lower", -150, 80), group="spine"))
    b.add(Joint("upper_thoracic_lateral_bending", "revolute", "upper_thoracic_flexion",
                frame_of(Y, Z, J),
                "Upper thoracic spine (T6/T7): lateral bending about the anterior axis (world +x "
                "at q = 0); + = bending to the right.", deg(-10, 10), 3.0,
                up_t("lower", -80, 80), group="spine"))
    b.add(Joint("upper_thoracic_axial_rotation", "revolute", "upper_thoracic_lateral_bending",
                frame_of(X, Z, J),
                "Upper thoracic spine (T6/T7): axial rotation about the trunk's long axis (world +z at "
                "q = 0); + = turning to the left. Range 35 deg a side: upper_body's lower (20) "
                "and upper (15) thoracic rotation together.", deg(-35, 35), 3.0,
                up_t("lower", -60, 60), group="spine",
                link=Link("upper trunk (UPT, SUPR-XYPH)", upt["mass"], up(xyph + (supr - xyph) *
                          (1 - upt["com"])), principal(upt["mass"], upt["r"], upt["L"]),
                          caps(0.43 if male else sh_z, 0.07 * k, 0.11 * gr))))

    # ---- neck and arms: models/upper_body.toml's structure (axes and senses)
    C7 = up(c7)
    hd_com = up(vertex - head["com"] * head["L"])
    b.add(Joint("neck_axial_rotation", "revolute", "upper_thoracic_axial_rotation",
                frame_of(Y, X, C7), "Neck (C7/T1): axial rotation about the trunk's long axis "
                "(world +z at q = 0); + = turning to the left.", deg(-60, 60), 6.0,
                up_t("upper", -15, 15), group="neck"))
    b.add(Joint("neck_lateral_bending", "revolute", "neck_axial_rotation", frame_of(Z, Y, C7),
                "Neck (C7/T1): lateral bending about the anterior axis (world +x at q = 0); + = "
                "bending to the right.", deg(-45, 45), 6.0, up_t("upper", -30, 30), group="neck"))
    b.add(Joint("neck_flexion", "revolute", "neck_lateral_bending", frame_of(Z, Y, C7),
                "Neck (C7/T1): flexion about the medio-lateral axis (world +y at q = 0); + = "
                "forward bending (flexion), - = extension.", deg(-45, 45), 6.0,
                up_t("upper", -40, 25), group="neck",
                link=Link("head + neck (VERT-CERV)", head["mass"], hd_com,
                          principal(head["mass"], head["r"], head["L"]),
                          [("sphere", up(vertex - 0.1 * k), 0.1 * k)])))

    def arm(side):
        R = side == "right"
        s, sy = ("r", -1.0) if R else ("l", 1.0)
        sc = np.array([0.0, sy * sc_y, h + sc_z])
        gh = np.array([0.0, sy * sh_y, h + sh_z])
        el = np.array([0.0, sy * sh_y, h + el_z])
        wr = np.array([0.0, sy * sh_y, h + wr_z])
        acro = np.array([0.0, sy * biacromial / 2, h + supr])
        ax = (lambda v: np.asarray(v, float)) if R else (lambda v: -MIRROR @ np.asarray(v, float))
        # x and z of each frame at q = 0, right side, from models/upper_body.toml
        if R:
            fr = {
                "clavicle_protraction": frame_of(-Y, -X, sc),
                "clavicle_elevation": frame_of(Z, -Y, np.array([0.0, sy * sc_y, h + sh_z])),
                "shoulder_flexion": frame_of(-Z, -X, gh),
                "shoulder_abduction": frame_of(Y, Z, gh),
                "shoulder_rotation": frame_of(X, -Y, el),
                "elbow_flexion": frame_of(-X, Z, el),
                "forearm_pronation": frame_of(Y, X, wr),
                "wrist_flexion": frame_of(Z, Y, wr),
                "wrist_deviation": frame_of(-Z, Y, wr),
            }
        else:
            fr = {
                "clavicle_retraction": frame_of(Y, X, sc),
                "clavicle_elevation": frame_of(-Z, -Y, np.array([0.0, sy * sc_y, h + sh_z])),
                "shoulder_flexion": frame_of(Z, X, gh),
                "shoulder_abduction": frame_of(Y, -Z, gh),
                "shoulder_rotation": frame_of(-X, -Y, el),
                "elbow_flexion": frame_of(X, -Z, el),
                "forearm_pronation": frame_of(Y, -X, wr),
                "wrist_flexion": frame_of(-Z, Y, wr),
                "wrist_deviation": frame_of(-Z, Y, wr),
            }
        del ax
        ua_com = gh + (el - gh) * uarm["com"]
        fa_com = el + (wr - el) * farm["com"]
        hd_c = wr + np.array([0, 0, -hand["com"] * hand["L"]])
        ar = 1.0 if male else 0.93
        ua = Link("upper arm", uarm["mass"], ua_com, principal(uarm["mass"], uarm["r"], uarm["L"]),
                  [("capsule", gh, el, 0.045 * ar)])
        # forearm and hand in neutral rotation: r_sag about world y, r_trans about world x
        fa = Link("forearm", farm["mass"], fa_com,
                  principal(farm["mass"], farm["r"], farm["L"], axes=(1, 0, 2)),
                  [("capsule", el, wr, 0.035 * ar)])
        hd = Link("hand", hand["mass"], hd_c,
                  principal(hand["mass"], hand["r"], hand["L"], axes=(1, 0, 2)),
                  [("capsule", wr + [0, 0, -0.035 * k], wr + [0, 0, -0.15 * k], 0.035 * ar)])
        up_ = lambda lo, hi: strength("upper", lo, hi)  # noqa: E731
        first = "clavicle_protraction" if R else "clavicle_retraction"
        d = lambda txt: txt  # noqa: E731
        rows = [
            (first, "upper_thoracic_axial_rotation", deg(-15, 30) if R else deg(-30, 15), 4.0,
             up_(-60, 60), None,
             d("Right shoulder girdle (sternoclavicular), protraction about the vertical axis "
               "through the sternal midline (world +z at q = 0); + = protraction (shoulder "
               "forward), - = retraction.") if R else
             d("Left shoulder girdle (sternoclavicular), rotation about the SAME vertical axis as "
               "r_clavicle_protraction (world +z; in a DH tree both children of one frame turn "
               "about its z axis), so for the left side + = RETRACTION (shoulder backward), - = "
               "protraction. Mirror: l_clavicle_retraction = -r_clavicle_protraction.")),
            ("clavicle_elevation", f"{s}_{first}", deg(-10, 40), 4.0, up_(-40, 80), None,
             f"{side.capitalize()} shoulder girdle (sternoclavicular), elevation about the "
             "anterior-posterior axis through the sternoclavicular joint (world "
             f"{'-' if R else '+'}x at q = 0); + = elevation (shrug), - = depression."),
            ("shoulder_flexion", f"{s}_clavicle_elevation", deg(-60, 180), 10.0, up_(-80, 70),
             None, "Glenohumeral flexion about the medio-lateral axis through the shoulder joint "
             "centre (world -y at q = 0, both sides); + = flexion (arm forward and up), - = "
             "extension; OpenSim's arm_flex."),
            ("shoulder_abduction", f"{s}_shoulder_flexion", deg(-30, 80), 10.0, up_(-90, 65),
             None, "Glenohumeral abduction about the anterior axis through the shoulder joint "
             f"centre (world {'-' if R else '+'}x at q = 0); + = abduction (arm sideways away "
             "from the body), - = adduction; OpenSim's arm_add = -shoulder_abduction. Upper "
             "limit 80 deg: at 90 deg the humeral axis would line up with the flexion axis "
             "(gimbal lock)."),
            ("shoulder_rotation", f"{s}_shoulder_abduction", deg(-90, 70), 10.0, up_(-40, 55),
             ua, "Glenohumeral axial rotation about the humeral long axis (world "
             f"{'+' if R else '-'}z at q = 0); + = internal (medial) rotation, - = external; "
             "OpenSim's arm_rot."),
            ("elbow_flexion", f"{s}_shoulder_rotation", deg(-5, 150), 12.0, up_(-50, 75), None,
             "Elbow flexion about the medio-lateral elbow axis (world -y at q = 0, both sides); "
             "+ = flexion, 0 = straight, - = hyperextension; OpenSim's elbow_flex."),
            ("forearm_pronation", f"{s}_elbow_flexion", deg(-80, 80), 12.0, up_(-11, 8), fa,
             "Forearm pronation/supination about the forearm long axis (world "
             f"{'+' if R else '-'}z at q = 0); 0 = neutral (thumb forward, palm facing the "
             "thigh), + = pronation (palm turns backward), - = supination; OpenSim's pro_sup - "
             "pi/2 (pro_sup = 0 is full supination)."),
            ("wrist_flexion", f"{s}_forearm_pronation", deg(-70, 80), 12.0, up_(-8, 12), None,
             "Wrist flexion about the radio-ulnar axis of the wrist (world "
             f"{'+' if R else '-'}x at q = 0); + = flexion (palm side), - = extension."),
            ("wrist_deviation", f"{s}_wrist_flexion", deg(-20, 30), 12.0, up_(-11, 9), hd,
             "Wrist radial/ulnar deviation about the palm-normal axis (world +y at q = 0, both "
             "sides); + = ulnar deviation (little-finger side, backward at q = 0), - = radial "
             "deviation."),
        ]
        for name, parent, lim, vel, tq, link, doc in rows:
            qn = 0.1 if name == "shoulder_abduction" else 0.26 if name == "elbow_flexion" else 0.0
            b.add(Joint(f"{s}_{name}", "revolute", parent, fr[name], doc, lim, vel, tq,
                        q_natural=qn, link=link, group="arm"))
        w = side
        b.point(f"{s}_shoulder", f"{s}_clavicle_elevation", acro,
                f"{w} acromion (half the biacromial breadth lateral, at suprasternale height)")
        b.point(f"{s}_elbow", f"{s}_shoulder_rotation", el, f"{w} elbow joint centre (EJC)")
        b.point(f"{s}_wrist", f"{s}_forearm_pronation", wr, f"{w} wrist joint centre (WJC)")
        b.point(f"{s}_hand", f"{s}_wrist_deviation", hd_c,
                f"{w} grip point: palm centre, taken at the de Leva hand COM")
        b.point(f"{s}_fingertip", f"{s}_wrist_deviation",
                wr + [0, 0, -FINGER[sex] / 1000.0],
                f"{w} tip of the middle finger (DA3), WJC-DA3 = {FINGER[sex] / 1000:.4f} m")

    arm("right")
    arm("left")
    b.point("head_top", "neck_flexion", up(vertex),
            f"vertex (top of the head), VERT-CERV = {head['L']:.4f} m above C7/T1")
    b.point("sternum", "upper_thoracic_axial_rotation", np.array([0.07 * k, 0.0, h + supr]),
            "suprasternal notch (SUPR); 0.07 m anterior of the plumb line is an estimate")
    b.point("l5s1", "lumbar_extension", L5,
            "L5/S1 joint centre, where the lumbar bending and rotation axes cross")
    # order the points as: upper body's, then the new ones
    order = ["head_top", "sternum"] + [f"{s}_{p}" for s in "rl" for p in
                                      ("shoulder", "elbow", "wrist", "hand", "fingertip")] \
        + ["l5s1"] + [f"{s}_{p}" for s in "rl" for p in
                      ("hip", "knee", "ankle", "mtp", "heel", "mt1", "mt5", "toe_tip")]
    b.points.sort(key=lambda p: order.index(p[0]))

    legs = [("hip_rotation", "hip_rotation"), ("knee_flexion", "knee_flexion"),
            ("knee_flexion", "subtalar_inversion"), ("subtalar_inversion", "knee_flexion"),
            ("subtalar_inversion", "subtalar_inversion"), ("mtp_flexion", "mtp_flexion"),
            ("subtalar_inversion", "mtp_flexion"), ("mtp_flexion", "subtalar_inversion")]
    b.pairs += [[f"r_{a}", f"l_{c}"] for a, c in legs]
    for s in "rl":
        for part in ("forearm_pronation", "wrist_deviation"):
            for trunk in ("pelvis_rotation", "thoracic_lateral_bending"):
                b.pairs.append([f"{s}_{part}", trunk])
    for a_, c_ in [("forearm_pronation", "forearm_pronation"), ("forearm_pronation",
                   "wrist_deviation"), ("wrist_deviation", "forearm_pronation"),
                   ("wrist_deviation", "wrist_deviation")]:
        b.pairs.append([f"r_{a_}", f"l_{c_}"])
    return b, world


# ----------------------------------------------------------------------------- checks


def segment_distance(p1, q1, p2, q2):
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    c, bb = d1 @ r, d1 @ d2
    den = a * e - bb * bb
    s = np.clip((bb * f - c * e) / den, 0, 1) if den > 1e-15 else 0.0
    tt = (bb * s + f) / e
    if tt < 0:
        tt, s = 0.0, np.clip(-c / a, 0, 1)
    elif tt > 1:
        tt, s = 1.0, np.clip((bb - c) / a, 0, 1)
    return np.linalg.norm(p1 + d1 * s - p2 - d2 * tt)


def check_inertia(i, what):
    assert np.allclose(i, i.T), what
    e = np.linalg.eigvalsh(i)
    assert e[0] > 0, f"{what}: not positive definite {e}"
    assert e[2] <= (e[0] + e[1]) * (1 + 1e-9), f"{what}: triangle inequality {e}"


def solve_all(b):
    """DH parameters of every joint, then the frames recomputed from them."""
    fk = {"base": np.eye(4)}
    for j in b.joints:
        j.dh = solve_dh(b.frame(j.parent), j.frame)
        fk[j.name] = fk[j.parent] @ dh_matrix(*j.dh)
        assert np.allclose(fk[j.name], j.frame, atol=1e-12), j.name
        j.fk = fk[j.name]
        if j.link is not None:
            check_inertia(j.link.inertia, j.name)
    return fk


def check_model(b, world, sex):
    fk = {j.name: j.fk for j in b.joints}
    # feet on the floor, mirror symmetry, masses
    for name, link, p, _ in b.points:
        if name.endswith(("heel", "mt1", "mt5", "toe_tip")):
            assert abs(p[2]) < 1e-12, name
        if name.startswith("r_"):
            q = next(pp for nn, _, pp, _ in b.points if nn == "l_" + name[2:])
            assert np.allclose(mirror_point(p), q), name
    total = sum(j.link.mass for j in b.joints if j.link)
    assert abs(total - world["BM"]) < 1e-9, total
    # self-collision pairs clear at q = 0 and at the natural posture's arms (shoulder
    # abduction 0.1 rad, elbow 0.26 rad) - checked here at q = 0 only, the Rust test does both
    shapes = {j.name: j.link.shapes for j in b.joints if j.link}
    for a, c in b.pairs:
        best = min(segment_distance(sa[1], sa[-2], sc[1], sc[-2]) - sa[-1] - sc[-1]
                   for sa in shapes[a] for sc in shapes[c])
        assert best > 0.004, f"{a} / {c}: clearance {best}"
    del fk


def check_against_upper_body(b, world):
    """The male model's neck and arms at q = 0 equal models/upper_body.toml's."""
    ub = tomllib.loads((ROOT / "models/upper_body.toml").read_text())
    W = {"base": np.eye(4)}
    shift = np.eye(4)
    shift[2, 3] = world["h"]
    for j in ub["joints"]:
        W[j["name"]] = W[j.get("parent", "base")] @ dh_matrix(
            j.get("theta0", 0.0), j.get("d0", 0.0), j.get("a", 0.0), j.get("alpha", 0.0))
    ours = {j.name: j for j in b.joints}
    same = [j["name"] for j in ub["joints"] if j["name"].startswith(("r_", "l_", "neck"))]
    trunk = {"lumbar_flexion": "pelvis_rotation", "thoracic_flexion": "thoracic_lateral_bending",
             "upper_thoracic_flexion": "upper_thoracic_axial_rotation"}
    for theirs_name, mine_name in list(trunk.items()) + [(n, n) for n in same]:
        j = next(j for j in ub["joints"] if j["name"] == theirs_name)
        if "link" not in j:
            continue
        lk, mine, F = j["link"], ours[mine_name].link, shift @ W[theirs_name]
        R = F[:3, :3]
        e = lk["inertia"]
        I = np.array([[e[0], e[3], e[4]], [e[3], e[1], e[5]], [e[4], e[5], e[2]]])
        assert abs(lk["mass"] - mine.mass) < 1e-9, theirs_name
        assert np.allclose(F[:3, 3] + R @ np.array(lk["com"]), mine.com, atol=2e-7), (theirs_name, F[:3, 3] + R @ np.array(lk["com"]), mine.com)
        assert np.allclose(R @ I @ R.T, mine.inertia, atol=1e-9), theirs_name
        for st, sm in zip(lk.get("shapes", []), mine.shapes):
            pts = [st["a"], st["b"]] if st["type"] == "capsule" else [st["center"]]
            for pt, pm in zip(pts, sm[1:-1]):
                assert np.allclose(F[:3, 3] + R @ np.array(pt), pm, atol=1e-9), theirs_name
            assert abs(st["radius"] - sm[-1]) < 1e-12, theirs_name
    for name in same:
        j = next(j for j in ub["joints"] if j["name"] == name)
        theirs = shift @ W[name]
        mine = ours[name]
        # the joint axis (parent z) and frame origin agree
        pa = shift @ W[j.get("parent")] if j.get("parent") in W else None
        assert np.allclose(theirs[:3, 3], mine.fk[:3, 3], atol=1e-9), name
        assert np.allclose(pa[:3, 2], b_parent_axis(b, mine), atol=1e-12), name
        for k in ("limits", "velocity_limit", "torque_limits", "q_natural"):
            mine_v = {"limits": mine.limits, "velocity_limit": mine.vel,
                      "torque_limits": mine.torque, "q_natural": mine.q_natural}[k]
            if k == "limits":
                assert np.allclose(j[k], mine_v, atol=6e-5), (name, j[k], mine_v)
            elif k == "q_natural":
                assert j.get(k, 0.0) == mine_v, name
            else:
                assert np.allclose(j[k], mine_v), (name, k)
    for p in ub["points"]:
        link = W[p["link"]]
        w = (shift @ link)[:3, :3] @ np.array(p["position"]) + (shift @ link)[:3, 3]
        mine = next(pp for nn, _, pp, _ in b.points if nn == p["name"])
        assert np.allclose(w, mine, atol=1e-9), (p["name"], w, mine)


def b_parent_axis(b, j):
    return b.frame(j.parent)[:3, 2]


# ----------------------------------------------------------------------------- output


def num(x):
    x = float(x)
    if x == 0.0:
        return "0.0"
    r = round(x, 12)
    return repr(r if r != 0 else 0.0)


def angle(x):
    return repr(float(x))


def vec(v):
    return "[" + ", ".join(num(x) for x in v) + "]"


def wvec(v):
    return "(" + ", ".join(f"{(0.0 if abs(x) < 5e-5 else x):.4f}" for x in v) + ")"


def wrap(text, indent="# ", width=92):
    out, line = [], indent
    for word in text.split():
        if len(line) + len(word) + 1 > width and line.strip() != "#":
            out.append(line.rstrip())
            line = indent
        line += word + " "
    out.append(line.rstrip())
    return out


HEADER = """\
# {title}
#
# GENERATED by tools/whole_body_model.py (python3 tools/whole_body_model.py) from the
# numbers in that script: edit the script, not this file. Its check mode (--check) fails
# when this file differs from what the script writes.
#
# {dof} degrees of freedom: a floating pelvis (six unactuated joints from the world: three
# prismatic, then three revolute), two legs (hip 3, knee 1, ankle 1, subtalar 1, toes 1),
# a lumbar group (3), a lower (2) and an upper (3) thoracic group, the neck (3) and two
# 9-DOF arms (shoulder girdle 2, glenohumeral 3, elbow 1, forearm 1, wrist 2) as in
# models/upper_body.toml.
#
# ----------------------------------------------------------------------------- frames
# Standard DH, 0-based (crates/motus-model/src/model.rs): joint j turns frame(parent) into
# frame(j) by T = Rz(theta0 + q) Tz(d0) Tx(a) Rx(alpha) (prismatic: Tz(d0 + q)); joint j
# rotates about (slides along) the z axis of its PARENT's frame; link j is fixed to frame(j).
# World: origin on the floor (z = 0) below the mid-point between the hip joint centres
# (MIDH) at q = 0, +x forward, +y to the body's left, +z up, gravity (0, 0, -9.81).
#
# q = 0 is upright standing with the feet flat on the floor z = 0 (heel, metatarsal heads and
# toe tips on z = 0), legs straight and vertical under the hip joint centres, feet parallel
# and pointing forward ({foot_gap:.3f} m apart centre to centre), trunk and head upright, arms
# hanging, elbows straight, forearms in neutral rotation (palms facing the thighs). The
# pelvis (MIDH) is then {h:.4f} m above the floor: ankle joint centre at the lateral malleolus
# height 0.039 H = {h_ankle:.4f} (Drillis & Contini 1966, in Winter, Biomechanics and Motor
# Control of Human Movement) + shank {shank:.4f} + thigh {thigh:.4f} (de Leva).
#
# Floating base: pelvis_z (world +z), pelvis_y (world +y), pelvis_x (world +x) slide the
# pelvis frame's origin (MIDH); then pelvis_tilt (about world -y, the line through the hip
# centres), pelvis_list (about the tilted forward axis) and pelvis_rotation (about the
# pelvis's long axis), OpenSim's pelvis rotation order and senses. All six are
# `actuated = false`: no torque limits, no stiffness; the optimal-control layer must make
# their generalized forces zero (supplied by contact forces). The translations come first
# (in the order z, y, x: the first joint slides along world z, and this order keeps every
# alpha in {{0, +-pi/2}}); translations commute, so the order is immaterial.
#
# The pelvis frame (frame(pelvis_rotation), which carries the pelvis) has its origin at MIDH
# and its z axis along the medio-lateral line through both hip joint centres (world -y at
# q = 0, x forward). In this DH tree every child of a frame rotates about that frame's z
# axis, so both hips start with flexion about the hip axis, with d0 = -+{hip_y:.5f} m placing
# each hip frame at its joint centre. The lumbar group starts with extension about the SAME
# line: its pivot is the hip axis, {l5s1:.4f} m below L5/S1, instead of L5/S1 itself. This
# is the model's main approximation: for a lumbar extension angle phi the trunk above L5/S1
# turns by phi as it should, but L5/S1 itself moves on a circle of radius {l5s1:.4f} m about
# the hip axis, 2 x {l5s1:.4f} x sin(phi / 2) from where an L5/S1 pivot would keep it:
# {d10:.4f} m at 10 deg, {d30:.4f} m at 30 deg, {d50:.4f} m at the 50-deg flexion limit
# (with the trunk above it displaced by the same amount). Lumbar bending and rotation then
# turn about axes through L5/S1 (OpenSim's lumbar order: extension, bending, rotation).
# The lumbar group carries no mass (the lower trunk is the pelvis), so the lower thoracic
# group (T12/L1, carrying the middle trunk) has flexion and lateral bending only: two 3-DOF
# groups with only massless frames between them always have one redundant DOF, the
# rotation about the line through their centres (a singular mass matrix). Its 20 deg of
# axial rotation go to the upper thoracic group (T6/T7: flexion, lateral bending, axial
# rotation, 35 deg a side, carrying the upper trunk). The neck and the arms keep
# models/upper_body.toml's structure and senses, and the
# clavicles and the neck are children of upper_thoracic_axial_rotation, whose frame z axis is
# the vertical through the sternal midline (so the left shoulder girdle is
# l_clavicle_retraction, the mirror of r_clavicle_protraction, as in upper_body).
#
# Legs, per side: hip flexion (pelvis frame z), hip adduction (anterior axis), hip rotation
# (thigh long axis) - OpenSim's order - about axes through the hip joint centre; knee flexion
# about the medio-lateral axis through the knee joint centre (thigh on hip_rotation, origin
# at the knee); ankle dorsiflexion about the medio-lateral axis through the ankle joint
# centre (shank on knee_flexion, origin at the ankle; a massless talus frame on
# ankle_dorsiflexion); subtalar inversion about the foot's long axis through the ankle joint
# centre (the foot on subtalar_inversion); MTP flexion about the oblique line through the 1st
# and 5th metatarsal head centres (the toes on mtp_flexion). Knee (+y) and ankle (-y) axes are
# antiparallel, so the knee frames have alpha = pi; the MTP axis is oblique, so the subtalar
# frames have a general alpha; every other alpha is 0 or +-pi/2. Left joints have the
# mirror-image senses: a given q on a left joint produces the mirror image (y -> -y) of the
# same q on the right joint, except l_clavicle_retraction (see above); mirrored postures
# negate pelvis_y, pelvis_list, pelvis_rotation and every lateral-bending and axial-rotation
# DOF of the spine. Each joint's comment gives its axis at q = 0 and the sense of positive q;
# angles map to the coordinates of OpenSim's full-body models through
# models/{mapping} (motus = sign * opensim + offset).
#
# Mass matrix: positive definite except where the middle DOF of a 3-DOF group reaches +-90
# deg (gimbal lock: pelvis_list, hip adduction, the lateral bendings, shoulder abduction);
# the limits keep every middle DOF well away from it.
#
# ----------------------------------------------------------------------------- inertia
# Segment parameters: de Leva P. (1996), "Adjustments to Zatsiorsky-Seluyanov's segment
# inertia parameters", J. Biomech. 29(9):1223-1230, Table 4, {SEX} values, for the reference
# subject of that table: stature {H} m, body mass {BM} kg (`reference_stature`,
# `reference_mass`). Mass in % of body mass; COM in % of the segment length from the first
# landmark; radii of gyration in % of the segment length about the sagittal (antero-posterior
# for the trunk and limbs), transverse (medio-lateral) and longitudinal axes; I = m (r L)^2,
# principal along the world axes at q = 0:
#
#   segment          landmarks   length  mass %  COM %   r_sag  r_trans  r_long   mass kg
{segments}
#
# {norm_note}The lower trunk (OMPH-MIDH) is the pelvis link's mass.
# The forearm and hand are in neutral rotation at q = 0, so for them r_sag (about the palm
# normal in the anatomical position) is about world y and r_trans about world x. For the
# foot (long axis = world x), r_long is about x, r_trans about y and r_sag about z (the axis
# in the sagittal plane normal to the long axis).
#
# Foot split: de Leva's foot is divided into the foot proper (hindfoot + midfoot with the
# metatarsals, on subtalar_inversion) and the toes (on mtp_flexion). The toes get
# {toes_pct:.2f} % of the foot mass, the ratio of the toes to talus + calcaneus + toes in
# OpenSim's LaiUhlrich2022 model (0.2166 / 1.5666 kg). The toes are a uniform box from the MTP
# line to the toe tip ({toes_l:.4f} x {toes_w:.4f} x {toes_h:.4f} m, estimate) with its COM
# midway and {toes_zc:.4f} m above the floor; the foot proper takes the rest, so that the two
# together have exactly de Leva's foot mass, COM ({foot_com_pct:.2f} % of HEEL-TTIP from the
# heel, {foot_com_z:.4f} m above the floor = 0.45 x ankle height, estimate) and inertia about
# that COM.
#
# ----------------------------------------------------------------------------- geometry
# Heights above MIDH at q = 0 (metres at the reference stature; everything scales):
{geometry}
#
# Foot (from the ankle joint centre forward, estimates as fractions of de Leva's foot length
# HEEL-TTIP = {Lf:.4f} m): back of the heel (pternion) 0.31 L behind the ankle (the heel
# marker of the LaiUhlrich2022 model is 0.081 m behind its ankle centre); heel contact point
# 0.06 L in front of the pternion; 1st metatarsal head 0.726 L from the pternion (ball-of-foot
# length / foot length of the US Army ANSUR 1988 survey) and 0.10 L medial of the foot's long
# axis; 5th metatarsal head 0.63 L from the pternion and 0.20 L lateral (the LaiUhlrich2022
# 5th-metatarsal marker is 0.087 m in front of its ankle centre and 0.054 m lateral); toe tip
# at L from the pternion on the long axis; metatarsal head centres (the MTP axis) 0.09 L above
# the floor. The named heel, metatarsal and toe-tip points are on the sole (z = 0 at q = 0).
#   right foot at q = 0, x forward of the ankle joint centre, y medial (+) or lateral (-):
{foot_table}
#
{hip_par}
#
{col_par}
#
# q_natural: 0.1 rad of shoulder abduction and 0.26 rad of elbow flexion (relaxed standing,
# as in upper_body), 0 elsewhere (standing).
#
# ----------------------------------------------------------------------------- limits
# Range of motion (deg), normal adult values:
#   AAOS (1965), Joint Motion: Method of Measuring and Recording: hip flexion 120, extension
#     30, abduction 45, adduction 30, internal and external rotation 45; knee flexion 135 (+5
#     of hyperextension, estimate, as at the elbow); ankle plantarflexion 50, dorsiflexion 20
#     (non-weight-bearing) widened to 30 (estimate: weight-bearing squats reach 20-25 deg in
#     OpenCap's squat trials, lunges 35-45); subtalar inversion 35, eversion 15 widened to 25
#     (estimate: OpenCap's walking trials reach -22 deg); great-toe MTP extension 70, flexion
#     45;
#   spine, neck, shoulder girdle and arms as in models/upper_body.toml (AAOS 1965, Kapandji,
#     Norkin & White): thoracolumbar flexion/extension/lateral bending/rotation divided over
#     the lumbar (50/15/15/10), lower thoracic (20/5/10/-) and upper thoracic (10/5/10/35)
#     groups (upper_body's lower thoracic rotation, 20, added to the upper thoracic 15);
#   floating base (not anatomical): pelvis tilt +-90 (OpenSim's range), list +-60 (gimbal
#     lock at 90), rotation +-180; horizontal translations +-10 m (a 20 m square floor),
#     vertical from 0.9 x standing height below (lying) to 0.5 x above (jumping).
# Velocity limits (rad/s, m/s; estimates well above ordinary movement): pelvis translations 10
# horizontal, 5 vertical; pelvis rotations 8; spine 3, neck 6, shoulder girdle 4, shoulder and
# hip 10, elbow, forearm, wrist, knee, ankle and toes 12, subtalar 8.
{tq_par}
"""

HIP_PAR = (
    "Hip joint centres {hip_sep:.4f} m apart ({hip_y:.5f} either side of the mid-plane), and "
    "OpenSim's pelvis origin (used by the mapping) {os_x:.5f} m in front of and {os_z:.5f} m "
    "above MIDH: the generic LaiUhlrich2022 model's pelvis (hip centres at (-0.056276, "
    "-0.07849, +-0.07726) m from its pelvis origin){hip_note}."
)
COL_PAR = (
    "Collision shapes (estimates): thigh capsule from 0.08 m below the hip joint centre to the "
    "knee, radius {r_th:.4f}; shank capsule knee to ankle, radius {r_sh:.4f}; foot capsule from "
    "the heel to the MTP line on the sole, radius {r_ft:.4f}; toes capsule, radius {r_toe:.4f}; "
    "trunk, head and arms as in models/upper_body.toml{shape_note}. Self-collision pairs: the "
    "legs against each other (thighs, shanks, shank vs the other foot, feet, toes, foot vs the "
    "other toes: what squats, lifts and walking can bring together) and upper_body's forearm "
    "and hand pairs (against the lower and middle trunk and the other arm). The hands are not "
    "paired with the thighs: they touch them at rest. Upper arms, head and upper trunk are not "
    "paired (as in upper_body)."
)
TQ_PAR = (
    "Torque limits (N m, [limit in the - sense, limit in the + sense]) of the legs: ESTIMATES "
    "of young-adult-male maximum isometric strength, rounded values of the order reported by "
    "Anderson, Madigan & Nussbaum (2007, J. Biomech. 40:3105-3113) and Harbo, Brincks & "
    "Andersen (2012, Eur. J. Appl. Physiol. 112:267-275) - not transcribed from their tables: "
    "hip extension 260 / flexion 170 / abduction 150 / adduction 150 / external rotation 60 / "
    "internal rotation 70; knee extension 260 / flexion 140; ankle plantarflexion 180 / "
    "dorsiflexion 45; subtalar eversion 30 / inversion 40 and toe extension 10 / flexion 20 "
    "(estimates). Spine, neck and arms: upper_body's estimates (lumbar extension 250 / flexion "
    "150 / bending 150 / rotation 80, ...).{strength_note} Scaled models scale them by (mass "
    "ratio) x (stature ratio). The floating-base joints have none (unactuated). No passive "
    "stiffness."
)


def write_model(b, world, sex, fk):
    t = DE_LEVA[sex]
    male = sex == "male"
    name = "whole_body" if male else "whole_body_female"
    mapping = f"{name}.opensim.toml"
    h, H, BM = world["h"], world["H"], world["BM"]
    rows = []
    labels = [("head", "VERT-CERV"), ("upper_trunk", "SUPR-XYPH"), ("middle_trunk", "XYPH-OMPH"),
              ("lower_trunk", "OMPH-MIDH"), ("upper_arm", "SJC-EJC"), ("forearm", "EJC-WJC"),
              ("hand", "WJC-MET3"), ("thigh", "HJC-KJC"), ("shank", "KJC-LMAL"),
              ("foot", "HEEL-TTIP")]
    for key, lm in labels:
        m, com, rs, rt, rl, length = t[key]
        two = key not in ("head", "upper_trunk", "middle_trunk", "lower_trunk")
        rows.append(f"#   {key.replace('_', ' ') + (' (x2)' if two else ''):<16} {lm:<11} "
                    f"{length:6.1f}  {m:6.2f}  {com:6.2f}  {rs:5.1f}  {rt:6.1f}  {rl:6.1f}  "
                    f"{m * world['norm'] / 100 * BM:8.4f}")
    fw = world["foot"]
    Lf = t["foot"][5] / 1000
    sh_y, sh_z = world["sh"]
    geo = [
        f"hip joint centres at 0 (MIDH), knee joint centres {-t['thigh'][5] / 1000:.4f}, ankle "
        f"joint centres {-(h - world['h_ankle']):.4f} (floor {-h:.4f});",
    ]
    if male:
        geo += [
            "spine, neck, shoulders and arms exactly as in models/upper_body.toml: suprasternale "
            "0.500 (acromion height 0.818 H, Drillis & Contini, less the hip height), trunk "
            "landmarks on the MIDH-SUPR line projected with 0.940: OMPH 0.137, XYPH 0.340; "
            "spine joint centres (estimates from typical vertebral heights, lumped) L5/S1 0.100, "
            "T12/L1 0.260, T6/T7 0.400, C7/T1 0.575, on the vertical through MIDH (the "
            "standing plumb line); vertex 0.8179, i.e. 1.7420 m above the floor, 1 mm above "
            "the table stature; biacromial breadth 0.400 (0.23 H), glenohumeral joint centres "
            "at y = +-0.180, z = 0.430 (Rab, Petuskey & Bagley 2002: 0.17 x biacromial breadth "
            "below the acromion, rounded to 0.07; 0.02 m medial, estimate); sternoclavicular "
            "joints at y = +-0.025, z = 0.490; elbow 0.1483, wrist -0.1206.",
        ]
    else:
        geo += [
            f"the vertex at the table stature: {world['vertex']:.4f} above MIDH; C7/T1 = vertex "
            f"- VERT-CERV = {world['c7']:.4f}; spine joint centres L5/S1 {world['l5s1']:.4f}, "
            f"T12/L1 {world['t12']:.4f}, T6/T7 {world['t6']:.4f}: the male model's estimates "
            "(0.100, 0.260, 0.400 of 0.575 to C7/T1) scaled to this C7/T1 height;",
            f"suprasternale {world['supr']:.4f}: the male construction (acromion height 0.818 H, "
            "Drillis & Contini, less the hip height) would put it above the SUPR-MIDH length of "
            "de Leva's female trunk, so the trunk landmarks are put on the vertical (projection "
            f"factor 1): OMPH {world['omph']:.4f}, XYPH {world['xyph']:.4f}, SUPR "
            f"{world['supr']:.4f}, and C7/T1 is {world['c7'] - world['supr']:.4f} above SUPR "
            "(male 0.075);",
            f"biacromial breadth {world['biacromial']:.4f} (0.225 H, estimate from adult-female "
            "survey means of about 0.22-0.23 of stature); glenohumeral joint centres at y = "
            f"+-{sh_y:.4f}, z = {sh_z:.4f} (0.17 x biacromial breadth below the acromion, Rab et "
            "al. 2002; 0.02 x H / 1.741 m medial, estimate); sternoclavicular joints at y = "
            f"+-{0.025 * world['k']:.4f}, z = {world['supr'] - 0.01 * world['k']:.4f}; elbow "
            f"{world['el_z']:.4f}, wrist {world['wr_z']:.4f}. Other male estimates (offsets, "
            "radii) scaled by H / 1.741 m, collision radii narrowed as noted below.",
        ]
    geo_lines = []
    for g in geo:
        geo_lines += wrap(g, "#   ")
    foot_table = (f"pternion {fw['pternion']:.4f}, heel {fw['heel']:.4f}, 1st MT "
                  f"({fw['mt1'][0]:.4f}, +{fw['mt1'][1]:.4f} medial), 5th MT ({fw['mt5'][0]:.4f}, "
                  f"-{fw['mt5'][1]:.4f} lateral), MTP axis crossing {fw['mtp']:.4f}, toe tip "
                  f"{fw['tip']:.4f}")
    ft = wrap(foot_table, "#     ", width=90)
    l5 = world["l5s1"]
    k = world["k"]
    fmt = dict(hip_sep=2 * world["hip_y"], hip_y=world["hip_y"], os_x=world["os_origin"][0],
               os_z=world["os_origin"][2],
               hip_note=("" if male else ", times H / 1.741 m (estimate: the female pelvis is "
                         "relatively wider, which this does not model)"),
               r_th=0.07 * (1 if male else 0.95), r_sh=0.045 * (1 if male else 0.95),
               r_ft=0.03 * (1 if male else 0.95), r_toe=0.012 * (1 if male else 0.95),
               shape_note=("" if male else " with the trunk and leg radii times 0.95 and the arm "
                           "radii times 0.93 (estimates from adult female / male girth ratios), "
                           "the middle- and upper-trunk capsules at the female segment heights"),
               strength_note=("" if male else " FEMALE limits: the male values times 0.66 (legs "
                              "and trunk) and 0.52 (neck, shoulder girdle, arms), the female / "
                              "male strength ratios of Miller et al. (1993, Eur. J. Appl. Physiol. "
                              "66:254-262)."))
    hip_par = "\n".join(wrap(HIP_PAR.format(**fmt)))
    col_par = "\n".join(wrap(COL_PAR.format(**fmt)))
    tq_par = "\n".join(wrap(TQ_PAR.format(**fmt)))
    text = HEADER.format(
        title=(f"{len(b.joints)}-DOF whole body ({'male' if male else 'female'}, de "
               "Leva 1996) on a floating pelvis, for squats, lifts and walking."),
        dof=len(b.joints), foot_gap=2 * world["hip_y"], h=h, h_ankle=world["h_ankle"],
        shank=t["shank"][5] / 1000, thigh=t["thigh"][5] / 1000, hip_y=world["hip_y"], l5s1=l5,
        d10=2 * l5 * math.sin(math.radians(5)), d30=2 * l5 * math.sin(math.radians(15)),
        d50=2 * l5 * math.sin(math.radians(25)), mapping=mapping, SEX=sex.upper(), H=H, BM=BM,
        segments="\n".join(rows),
        norm_note=("The percentages add up to 100.00. " if male else
                   "The percentages add up to 99.99; each is multiplied by 100 / 99.99 so that "
                   "the segments add up to the body mass. "),
        toes_pct=100 * TOES_FRACTION,
        toes_l=fw["tip"] - fw["mtp"], toes_w=0.40 * Lf, toes_h=fw["z_mt"],
        toes_zc=0.5 * fw["z_mt"], foot_com_pct=t["foot"][1], foot_com_z=0.45 * world["h_ankle"],
        geometry="\n".join(geo_lines), Lf=Lf, foot_table="\n".join(ft),
        hip_par=hip_par, col_par=col_par, tq_par=tq_par,
    )
    desc = (f"{len(b.joints)}-DOF whole body on a floating pelvis (six unactuated joints): "
            "de Leva (1996, J. Biomech. 29:1223-1230) "
            f"{sex} segment parameters for {H} m / {BM} kg, the foot split into foot and toes "
            "after OpenSim's LaiUhlrich2022 model; ranges of motion from AAOS (1965); torque "
            "limits are estimates of the order of Anderson et al. (2007) and Harbo et al. "
            "(2012); lumbar extension pivots about the hip axis "
            f"({l5:.3f} m below L5/S1). q = 0: standing, feet flat on z = 0, arms hanging.")
    out = [text.rstrip("\n"), f'name = "{name}"', f'description = "{desc}"',
           "gravity = [0.0, 0.0, -9.81]", f"reference_stature = {H}", f"reference_mass = {BM}",
           "",
           "# ----------------------------------------------------------------------------- "
           "self-collision",
           "self_collision = ["]
    out += [f'    ["{a}", "{c}"],' for a, c in b.pairs]
    out += ["]", ""]
    for j in b.joints:
        out += emit_joint(b, j)
    out += ["", "# ----------------------------------------------------------------------------- "
            "points"]
    for pname, link, p, doc in b.points:
        lf = next(j.fk for j in b.joints if j.name == link)
        local = lf[:3, :3].T @ (p - lf[:3, 3])
        out += [""] + ["[[points]]"] + wrap(f"{doc}; at q = 0: world {wvec(p)}") + [
            f'name = "{pname}"', f'link = "{link}"', f"position = {vec(local)}"]
    return "\n".join(out) + "\n"


def emit_joint(b, j):
    p = b.frame(j.parent)
    axis, through = p[:3, 2], p[:3, 3]
    lines = ["", "[[joints]]"]
    lines += wrap(j.doc)
    lines += wrap(f"q = 0: axis along world {wvec(axis)} through {wvec(through)}; "
                  f"frame({j.name}) origin at world {wvec(j.fk[:3, 3])}")
    theta0, d0, a, alpha = j.dh
    lines += [f'name = "{j.name}"', f'type = "{j.kind}"', f'parent = "{j.parent}"']
    if theta0 != 0.0:
        lines.append(f"theta0 = {angle(theta0)}")
    if d0 != 0.0:
        lines.append(f"d0 = {num(d0)}")
    if a != 0.0:
        lines.append(f"a = {num(a)}")
    if alpha != 0.0:
        lines.append(f"alpha = {angle(alpha)}")
    lo, hi = j.limits
    if j.kind == "revolute":
        lines.append(f"limits = [{round(lo, 4)}, {round(hi, 4)}]  # "
                     f"[{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg")
    else:
        lines.append(f"limits = [{num(lo)}, {num(hi)}]  # m")
    if j.q_natural != 0.0:
        lines.append(f"q_natural = {j.q_natural}")
    lines.append(f"velocity_limit = {j.vel}")
    if j.torque is not None:
        lines.append(f"torque_limits = [{float(j.torque[0])}, {float(j.torque[1])}]")
    if not j.actuated:
        lines.append("actuated = false")
    if j.link is not None:
        ln = j.link
        R, o = j.fk[:3, :3], j.fk[:3, 3]
        com = R.T @ (ln.com - o)
        I = R.T @ ln.inertia @ R
        I[np.abs(I) < 1e-14] = 0.0
        pm = np.diag(ln.inertia)
        lines += ["", "[joints.link]"]
        lines += wrap(f"{ln.label}: COM at world {wvec(ln.com)} at q = 0; moments about the COM "
                      f"along world x, y, z at q = 0: [{pm[0]:.6f}, {pm[1]:.6f}, {pm[2]:.6f}] "
                      "kg m^2" + ("" if np.allclose(ln.inertia, np.diag(pm)) else
                                  " (with products of inertia)"))
        lines += [f"mass = {num(ln.mass)}", f"com = {vec(com)}",
                  f"# inertia: [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] in frame({j.name}) axes",
                  "inertia = [" + ", ".join(num(v) for v in (I[0, 0], I[1, 1], I[2, 2], I[0, 1],
                                                             I[0, 2], I[1, 2])) + "]"]
        for s in ln.shapes:
            lines.append("[[joints.link.shapes]]")
            if s[0] == "capsule":
                lines += ['type = "capsule"', f"a = {vec(R.T @ (s[1] - o))}",
                          f"b = {vec(R.T @ (s[2] - o))}", f"radius = {num(s[3])}"]
            else:
                lines += ['type = "sphere"', f"center = {vec(R.T @ (s[1] - o))}",
                          f"radius = {num(s[2])}"]
    return lines


MAP_HEADER = """\
# OpenSim coordinates -> {model} joints.
#
# GENERATED by tools/whole_body_model.py together with models/{model}.toml: edit the script.
#
#     motus = sign * opensim + offset
#
# i.e. each entry turns the value of the OpenSim coordinate `opensim` (rad, or m for the
# pelvis translations) into the value of the motus joint `motus` (rad or m). The loader is
# motus_model::mapping (crates/motus-model/src/mapping.rs); it rejects unknown keys and
# checks that every motus joint exists in the model.
#
# OpenSim model: LaiUhlrich2022 (OpenCap's full-body model, Rajagopal et al. 2016 lineage),
# the model of the OpenCap validation motions (Uhlrich et al. 2023, processed by
# AddBiomechanics). Its conventions: world (ground)
# y up, x forward, z to the right; the pelvis free joint is pelvis_tx/ty/tz (pelvis origin
# in the ground frame) then pelvis_tilt (about z), pelvis_list (x), pelvis_rotation (y),
# body-fixed; hips flexion (z), adduction (x), rotation (y); back lumbar_extension (z),
# lumbar_bending (x), lumbar_rotation (y); shoulders arm_flex (z), arm_add (x), arm_rot (y);
# knee_angle + in flexion; ankle_angle + in dorsiflexion; subtalar_angle + in inversion;
# mtp_angle + in toe flexion (its axis points medially: toes down); hip_flexion + in flexion;
# lumbar_extension + in extension; arm_add + in adduction; arm_rot + internal; elbow_flex +
# in flexion; pro_sup + in pronation, 0 = full supination (palm forward). All of these
# senses were read off the model's joint axes (right and left alike: OpenSim's left joints
# have mirrored axes, as motus's do).
#
# World axes: motus x = OpenSim x, motus y = -OpenSim z, motus z = OpenSim y.
#
# Exact and approximate entries. The pelvis rotations, hips, lumbar group and shoulder
# rotations use the same axes in the same order in both models (OpenSim's axes at zero
# coordinates are motus's at q = 0), so the orientations they give are the same, provided
# the motus joints that OpenSim does not have stay at 0 (thoracic and upper thoracic groups,
# neck, clavicles, wrists: OpenSim's torso is one rigid body and its hands are welded to the
# radius). The knee, ankle, subtalar, MTP, elbow and forearm axes of OpenSim are oblique
# (e.g. the subtalar axis rises about 37 deg forward, the ankle axis is tilted 10 deg, the
# knee is a coupled joint): there the angle is mapped as the like-named anatomical angle.
#
# Pelvis translations: OpenSim translates its pelvis origin, motus its pelvis frame origin
# (MIDH). `pelvis_origin` is OpenSim's pelvis origin on the motus pelvis link (frame(link)
# coordinates, m at the model's reference stature): {os_x:.5f} m in front of and {os_z:.5f} m
# above MIDH at q = 0. The offsets of the three translations are minus that point's world
# coordinates at q = 0 (for pelvis_ty also minus the standing height {h:.5f} m of MIDH), so
# `sign * opensim + offset` is exact while the pelvis is not rotated; for a rotated pelvis
# the point moves with it, and OpenSimMapping::to_motus subtracts that motion from the
# translations (exact for any pelvis rotation). Lengths (these offsets and `pelvis_origin`)
# are for the reference stature; the loader scales them by its `length_scale` argument,
# stature / reference stature of the (scaled) model.
"""


def write_mapping(b, world, sex):
    male = sex == "male"
    model = "whole_body" if male else "whole_body_female"
    pel = next(j for j in b.joints if j.name == "pelvis_rotation")
    r_world = world["os_origin"]
    local = pel.fk[:3, :3].T @ r_world
    h = world["h"]
    entries = [
        ("pelvis_tilt", "pelvis_tilt", 1, 0.0, None),
        ("pelvis_list", "pelvis_list", 1, 0.0, None),
        ("pelvis_rotation", "pelvis_rotation", 1, 0.0, None),
        ("pelvis_tx", "pelvis_x", 1, -r_world[0], "m; motus x = OpenSim x"),
        ("pelvis_ty", "pelvis_z", 1, -(h + r_world[2]), "m; motus z = OpenSim y"),
        ("pelvis_tz", "pelvis_y", -1, -r_world[1], "m; motus y = -OpenSim z"),
    ]
    for s in "rl":
        entries += [
            (f"hip_flexion_{s}", f"{s}_hip_flexion", 1, 0.0, None),
            (f"hip_adduction_{s}", f"{s}_hip_adduction", 1, 0.0, None),
            (f"hip_rotation_{s}", f"{s}_hip_rotation", 1, 0.0, None),
            (f"knee_angle_{s}", f"{s}_knee_flexion", 1, 0.0, "approximate: coupled OpenSim knee"),
            (f"ankle_angle_{s}", f"{s}_ankle_dorsiflexion", 1, 0.0, "approximate: oblique axis"),
            (f"subtalar_angle_{s}", f"{s}_subtalar_inversion", 1, 0.0,
             "approximate: oblique axis"),
            (f"mtp_angle_{s}", f"{s}_mtp_flexion", 1, 0.0, "approximate: oblique axis"),
        ]
    entries += [
        ("lumbar_extension", "lumbar_extension", 1, 0.0, None),
        ("lumbar_bending", "lumbar_bending", 1, 0.0, None),
        ("lumbar_rotation", "lumbar_rotation", 1, 0.0, None),
    ]
    for s in "rl":
        entries += [
            (f"arm_flex_{s}", f"{s}_shoulder_flexion", 1, 0.0, None),
            (f"arm_add_{s}", f"{s}_shoulder_abduction", -1, 0.0, "adduction = -abduction"),
            (f"arm_rot_{s}", f"{s}_shoulder_rotation", 1, 0.0, None),
            (f"elbow_flex_{s}", f"{s}_elbow_flexion", 1, 0.0, "approximate: oblique axis"),
            (f"pro_sup_{s}", f"{s}_forearm_pronation", 1, -HALF_PI,
             "OpenSim 0 = full supination; motus 0 = neutral; approximate axis"),
        ]
    out = [MAP_HEADER.format(model=model, os_x=r_world[0], os_z=r_world[2], h=h).rstrip("\n"),
           f'model = "{model}"', 'opensim_model = "LaiUhlrich2022"',
           'convention = "motus = sign * opensim + offset"', "",
           "[pelvis_origin]",
           f"# at q = 0: world {wvec(np.array([0, 0, h]) + r_world)}",
           'link = "pelvis_rotation"', f"position = {vec(local)}"]
    for os_name, motus, sign, off, note in entries:
        out += ["", "[[coordinates]]"]
        if note:
            out.append(f"# {note}")
        out += [f'opensim = "{os_name}"', f'motus = "{motus}"', f"sign = {float(sign)}",
                f"offset = {angle(off) if off == -HALF_PI else num(off)}"]
    return "\n".join(out) + "\n"


def generate():
    files = {}
    for sex in ("male", "female"):
        b, world = build(sex)
        fk = solve_all(b)
        check_model(b, world, sex)
        if sex == "male":
            check_against_upper_body(b, world)
        name = "whole_body" if sex == "male" else "whole_body_female"
        files[f"models/{name}.toml"] = write_model(b, world, sex, fk)
        files[f"models/{name}.opensim.toml"] = write_mapping(b, world, sex)
    return files


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true",
                    help="compare with the files on disk instead of writing them")
    args = ap.parse_args()
    files = generate()
    stale = []
    for rel, text in files.items():
        path = ROOT / rel
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(rel)
        else:
            path.write_text(text)
            print(f"wrote {rel}")
    if stale:
        print("out of date (run python3 tools/whole_body_model.py): " + ", ".join(stale))
        sys.exit(1)


if __name__ == "__main__":
    main()
