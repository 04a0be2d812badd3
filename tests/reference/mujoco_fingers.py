"""What the MuJoCo references of the 3D hand share: the links' inertia and where each
finger's two joints sit in MuJoCo's state vectors."""


def rod(length, mass):
    """A uniform rod along the body's z axis: mass at mid-length, m l^2 / 12 about it."""
    i = mass * length * length / 12.0
    return (f'<inertial pos="0 0 {length / 2.0!r}" mass="{mass!r}" '
            f'diaginertia="{i!r} {i!r} 1e-12"/>')


def joints(model, n):
    """Per finger f0..f(n-1), the (dof, qpos) addresses of its joints q2 and q3."""
    names = [[model.joint(f"f{i}_{q}") for q in ("q2", "q3")] for i in range(n)]
    return ([[j.dofadr[0] for j in f] for f in names],
            [[j.qposadr[0] for j in f] for f in names])
