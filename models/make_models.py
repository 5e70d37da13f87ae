"""Write the paper's bipeds (Table 2) as URDF files: ``python models/make_models.py``.

The URDF files are the single source of truth for the robot; this script only keeps the
two of them consistent with Table 2 of Fujimoto & Kawamura (1998) and with each other.

Table 2 (all 0.99 m, 28.744 kg):
  head  0.14 x 0.14 x 0.14 m   2.744 kg      arm   0.3 m   3.5 kg (each)
  body  0.4 m                  8 kg          thigh 0.2 m   2 kg (each)
  shin  0.2 m                  2 kg (each)   foot  0.2 x 0.1 m (d x w)   1.5 kg (each)

Joint motors and brackets are lumped into small links between coincident joint axes;
their mass is taken from the Table 2 part they belong to, so every part sums to Table 2:
thigh = hip_yaw_link + hip_roll_link + thigh, foot = ankle_link + foot,
arm = shoulder_pitch_link + shoulder_roll_link + upper_arm + forearm.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent

# Geometry [m] (Table 2 and choices consistent with it: 0.05 + 0.2 + 0.2 + 0.4 + 0.14 = 0.99).
FOOT_SIZE = (0.2, 0.1, 0.05)  # d x w (Table 2) x sole-to-ankle height
SHIN_LENGTH = 0.2  # Table 2
THIGH_LENGTH = 0.2  # Table 2
BODY_SIZE = (0.15, 0.24, 0.4)  # d x w x h; h = 0.4 (Table 2)
HEAD_SIZE = 0.14  # cube (Table 2)
UPPER_ARM_LENGTH = 0.15  # arm 0.3 (Table 2) = upper arm + forearm
FOREARM_LENGTH = 0.15
HIP_Y = 0.06  # lateral hip offset from the body center line
SHOULDER_Y = 0.15
SHOULDER_Z = 0.37  # above the hip line

# Masses [kg] (Table 2 split into lumped motor links).
M_BODY = 8.0
M_HEAD = 2.744
M_SMALL = 0.1  # each lumped motor/bracket link
M_THIGH = 2.0 - 2 * M_SMALL
M_SHIN = 2.0
M_FOOT = 1.5 - M_SMALL
M_UPPER_ARM = 1.65
M_FOREARM = 3.5 - 2 * M_SMALL - M_UPPER_ARM
SMALL_RADIUS = 0.03  # lumped links are solid spheres of this radius

DAMPING = 0.1  # [N m s/rad] viscous joint damping D_i (Eq 62)
EFFORT = 150.0  # [N m]
VELOCITY = 20.0  # [rad/s]

COLORS = {
    "body": "0.25 0.35 0.6 1",
    "head": "0.9 0.8 0.65 1",
    "limb": "0.75 0.75 0.8 1",
    "motor": "0.2 0.2 0.2 1",
    "foot": "0.6 0.25 0.2 1",
}


def _box_inertia(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    """Principal inertias of a solid box of mass m and sides a (x), b (y), c (z)."""
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _cyl_inertia(m: float, r: float, length: float) -> tuple[float, float, float]:
    """Principal inertias of a solid cylinder along z."""
    i_xy = m * (3 * r * r + length * length) / 12
    return (i_xy, i_xy, m * r * r / 2)


def _sphere_inertia(m: float, r: float) -> tuple[float, float, float]:
    i = 2 * m * r * r / 5
    return (i, i, i)


def _inertial(m: float, xyz: tuple, inertia: tuple) -> str:
    ix, iy, iz = inertia
    return (
        "    <inertial>\n"
        f'      <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" rpy="0 0 0"/>\n'
        f'      <mass value="{m:.6g}"/>\n'
        f'      <inertia ixx="{ix:.9g}" ixy="0" ixz="0" iyy="{iy:.9g}" iyz="0" izz="{iz:.9g}"/>\n'
        "    </inertial>\n"
    )


def _visual(geometry: str, xyz: tuple, color: str, rpy: str = "0 0 0") -> str:
    return (
        f'    <visual>\n      <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" rpy="{rpy}"/>\n'
        f"      <geometry>{geometry}</geometry>\n"
        f'      <material name="{color}"><color rgba="{COLORS[color]}"/></material>\n'
        "    </visual>\n"
    )


def _link(name: str, body: str) -> str:
    return f'  <link name="{name}">\n{body}  </link>\n'


def _joint(name, parent, child, axis, xyz, lower, upper) -> str:
    return (
        f'  <joint name="{name}" type="revolute">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{axis}"/>\n'
        f'    <limit lower="{lower}" upper="{upper}" effort="{EFFORT}" velocity="{VELOCITY}"/>\n'
        f'    <dynamics damping="{DAMPING}"/>\n'
        "  </joint>\n"
        f'  <transmission name="{name}_trans" type="SimpleTransmission">\n'
        f'    <joint name="{name}"/>\n'
        f'    <actuator name="{name}_motor">'
        "<mechanicalReduction>1</mechanicalReduction></actuator>\n"
        "  </transmission>\n"
    )


def _small_link(name: str) -> str:
    geom = f'<sphere radius="{SMALL_RADIUS}"/>'
    return _link(
        name,
        _inertial(M_SMALL, (0, 0, 0), _sphere_inertia(M_SMALL, SMALL_RADIUS))
        + _visual(geom, (0, 0, 0), "motor"),
    )


def _leg(side: str) -> str:
    """Six joints: hip yaw, roll, pitch; knee; ankle pitch, roll (issue 2)."""
    y = -HIP_Y if side == "r" else HIP_Y
    out = ""
    out += _small_link(f"{side}_hip_yaw_link")
    out += _joint(f"{side}_hip_yaw", "body", f"{side}_hip_yaw_link", "0 0 1", (0, y, 0), -0.8, 0.8)
    out += _small_link(f"{side}_hip_roll_link")
    out += _joint(
        f"{side}_hip_roll",
        f"{side}_hip_yaw_link",
        f"{side}_hip_roll_link",
        "1 0 0",
        (0, 0, 0),
        -0.6,
        0.6,
    )
    r = 0.035
    out += _link(
        f"{side}_thigh",
        _inertial(M_THIGH, (0, 0, -THIGH_LENGTH / 2), _cyl_inertia(M_THIGH, r, THIGH_LENGTH))
        + _visual(
            f'<cylinder radius="{r}" length="{THIGH_LENGTH}"/>', (0, 0, -THIGH_LENGTH / 2), "limb"
        ),
    )
    out += _joint(
        f"{side}_hip_pitch",
        f"{side}_hip_roll_link",
        f"{side}_thigh",
        "0 1 0",
        (0, 0, 0),
        -1.6,
        1.0,
    )
    out += _link(
        f"{side}_shin",
        _inertial(M_SHIN, (0, 0, -SHIN_LENGTH / 2), _cyl_inertia(M_SHIN, r, SHIN_LENGTH))
        + _visual(
            f'<cylinder radius="{r}" length="{SHIN_LENGTH}"/>', (0, 0, -SHIN_LENGTH / 2), "limb"
        ),
    )
    out += _joint(
        f"{side}_knee",
        f"{side}_thigh",
        f"{side}_shin",
        "0 1 0",
        (0, 0, -THIGH_LENGTH),
        -0.05,
        2.4,
    )
    out += _small_link(f"{side}_ankle_link")
    out += _joint(
        f"{side}_ankle_pitch",
        f"{side}_shin",
        f"{side}_ankle_link",
        "0 1 0",
        (0, 0, -SHIN_LENGTH),
        -1.0,
        1.0,
    )
    fx, fy, fz = FOOT_SIZE
    box = f'<box size="{fx} {fy} {fz}"/>'
    center = (0, 0, -fz / 2)
    out += _link(
        f"{side}_foot",
        _inertial(M_FOOT, center, _box_inertia(M_FOOT, fx, fy, fz))
        + _visual(box, center, "foot")
        + f'    <collision>\n      <origin xyz="0 0 {-fz / 2:.6g}" rpy="0 0 0"/>\n'
        f"      <geometry>{box}</geometry>\n    </collision>\n",
    )
    out += _joint(
        f"{side}_ankle_roll", f"{side}_ankle_link", f"{side}_foot", "1 0 0", (0, 0, 0), -0.6, 0.6
    )
    return out


def _arm(side: str, dofs: int) -> str:
    """Four joints (shoulder pitch, roll, yaw; elbow) or one (shoulder pitch, rigid arm)."""
    y = -SHOULDER_Y if side == "r" else SHOULDER_Y
    r = 0.03
    la, lf = UPPER_ARM_LENGTH, FOREARM_LENGTH
    if dofs == 1:
        m = 3.5
        length = la + lf
        body = _inertial(m, (0, 0, -length / 2), _cyl_inertia(m, r, length)) + _visual(
            f'<cylinder radius="{r}" length="{length}"/>', (0, 0, -length / 2), "limb"
        )
        return _link(f"{side}_arm", body) + _joint(
            f"{side}_shoulder_pitch", "body", f"{side}_arm", "0 1 0", (0, y, SHOULDER_Z), -3.0, 3.0
        )
    roll_lo, roll_hi = (-1.5, 0.2) if side == "r" else (-0.2, 1.5)
    out = _small_link(f"{side}_shoulder_pitch_link")
    out += _joint(
        f"{side}_shoulder_pitch",
        "body",
        f"{side}_shoulder_pitch_link",
        "0 1 0",
        (0, y, SHOULDER_Z),
        -3.0,
        3.0,
    )
    out += _small_link(f"{side}_shoulder_roll_link")
    out += _joint(
        f"{side}_shoulder_roll",
        f"{side}_shoulder_pitch_link",
        f"{side}_shoulder_roll_link",
        "1 0 0",
        (0, 0, 0),
        roll_lo,
        roll_hi,
    )
    out += _link(
        f"{side}_upper_arm",
        _inertial(M_UPPER_ARM, (0, 0, -la / 2), _cyl_inertia(M_UPPER_ARM, r, la))
        + _visual(f'<cylinder radius="{r}" length="{la}"/>', (0, 0, -la / 2), "limb"),
    )
    out += _joint(
        f"{side}_shoulder_yaw",
        f"{side}_shoulder_roll_link",
        f"{side}_upper_arm",
        "0 0 1",
        (0, 0, 0),
        -1.5,
        1.5,
    )
    out += _link(
        f"{side}_forearm",
        _inertial(M_FOREARM, (0, 0, -lf / 2), _cyl_inertia(M_FOREARM, 0.027, lf))
        + _visual(f'<cylinder radius="0.027" length="{lf}"/>', (0, 0, -lf / 2), "limb"),
    )
    out += _joint(
        f"{side}_elbow", f"{side}_upper_arm", f"{side}_forearm", "0 1 0", (0, 0, -la), -2.5, 0.05
    )
    return out


def _robot(name: str, arm_dofs: int, comment: str) -> str:
    bx, by, bz = BODY_SIZE
    body = _inertial(M_BODY, (0, 0, bz / 2), _box_inertia(M_BODY, bx, by, bz)) + _visual(
        f'<box size="{bx} {by} {bz}"/>', (0, 0, bz / 2), "body"
    )
    h = HEAD_SIZE
    head = _inertial(M_HEAD, (0, 0, h / 2), _box_inertia(M_HEAD, h, h, h)) + _visual(
        f'<box size="{h} {h} {h}"/>', (0, 0, h / 2), "head"
    )
    head_joint = (
        '  <joint name="neck" type="fixed">\n    <parent link="body"/>\n    <child link="head"/>\n'
        f'    <origin xyz="0 0 {bz:.6g}" rpy="0 0 0"/>\n  </joint>\n'
    )
    # Joint order (= MultibodyPlant joint index order = RobotModel.joint_names):
    # right leg, left leg, right arm, left arm (Fig. 4 / Table 1 indexing for biped14).
    parts = _link("body", body) + _leg("r") + _leg("l") + _arm("r", arm_dofs) + _arm("l", arm_dofs)
    parts += _link("head", head) + head_joint
    return (
        '<?xml version="1.0"?>\n'
        f"<!-- {comment}\n     Generated by models/make_models.py from Table 2 of Fujimoto & "
        "Kawamura (1998).\n     Base link: body (origin on the hip line, z up, x forward, "
        "y left). -->\n"
        f'<robot name="{name}">\n{parts}</robot>\n'
    )


def main() -> None:
    (HERE / "biped20.urdf").write_text(
        _robot(
            "biped20",
            4,
            "The paper's 20-axis humanoid: 6 joints per leg, 4 per arm; 0.99 m, 28.744 kg.",
        )
    )
    (HERE / "biped14.urdf").write_text(
        _robot(
            "biped14",
            1,
            "The paper's 14-axis biped (Fig. 4, Table 1): 6 joints per leg, 1 per arm.",
        )
    )


if __name__ == "__main__":
    main()
