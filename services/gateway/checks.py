"""Pure request checks and messages of the gateway: what a mode uses, what can be refused
before any backend runs, why a result is empty, and client-facing field names."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from adavlg.codecs import FieldViolation, InvalidArgumentError, is_set
from adavlg.v1 import grasp_pb2, mapper_pb2, reasoner_pb2, types_pb2

_INTERFACE, _CLUTTERED, _FUNCTIONAL = (grasp_pb2.GRASP_MODE_INTERFACE,
                                       grasp_pb2.GRASP_MODE_CLUTTERED,
                                       grasp_pb2.GRASP_MODE_FUNCTIONAL)
MODE_NAMES = {_INTERFACE: "interface", _CLUTTERED: "cluttered", _FUNCTIONAL: "functional"}


def _given(request: grasp_pb2.PlanGraspRequest) -> dict[str, bool]:
    """Which optional fields of the request carry something."""
    return {
        "interface": request.HasField("interface"),
        "scene_points_m": is_set(request.scene_points_m),
        "table_z_m": request.HasField("table_z_m"),
        "views": len(request.views) > 0,
        "target": request.HasField("target"),
        "workspace": request.HasField("workspace"),
        "instruction": bool(request.instruction),
        "reasoner_backend": request.reasoner_backend != 0,
    }


# Fields each implemented mode reads (proto/adavlg/v1/grasp.proto, orchestrator.py);
# ``hand``, ``mode`` and ``constraints`` are read by every mode.
MODE_FIELDS = {
    _INTERFACE: {"interface", "scene_points_m", "table_z_m"},
    _CLUTTERED: {"views", "target", "workspace"},
    _FUNCTIONAL: {"views", "target", "workspace", "instruction", "reasoner_backend"},
}
# Fields only the functional mode reads.
_FUNCTIONAL_ONLY = {"instruction", "reasoner_backend"}


def check_enums(request: grasp_pb2.PlanGraspRequest) -> None:
    """An undefined enum value (gRPC lets any integer through) is refused, not read as 0."""
    if request.reasoner_backend not in reasoner_pb2.ReasonerBackend.values():
        names = ", ".join(reasoner_pb2.ReasonerBackend.keys())
        raise InvalidArgumentError.single(
            "reasoner_backend", f"undefined value {request.reasoner_backend}; one of {names}")


def check_mode_fields(request: grasp_pb2.PlanGraspRequest, mode: int) -> None:
    """Refuse every field the request's mode would ignore: nothing a client sends is lost."""
    used = MODE_FIELDS[mode]
    violations = []
    for name, given in _given(request).items():
        if not given or name in used:
            continue
        owners = [MODE_NAMES[m] for m, fields in MODE_FIELDS.items() if name in fields]
        if name in _FUNCTIONAL_ONLY:
            owners = ["functional"]
        violations.append(FieldViolation(
            name, f"not used in mode '{MODE_NAMES[mode]}'; only mode "
            f"{' / '.join(repr(o) for o in owners)} reads it: drop it or change the mode"))
    if violations:
        raise InvalidArgumentError(violations)


def check_target(request: grasp_pb2.PlanGraspRequest) -> None:
    """What can be checked of a pixel target without perception: its view and its bounds."""
    if request.target.WhichOneof("target") != "pixel":
        return
    px = request.target.pixel
    if px.view_index >= len(request.views):
        raise InvalidArgumentError.single(
            "target.pixel.view_index", f"{px.view_index} is not a view of this request "
            f"(it has {len(request.views)})")
    intr = request.views[px.view_index].intrinsics
    violations = [FieldViolation(f"target.pixel.{axis}",
                                 f"{value} outside the {intr.width}x{intr.height} image of "
                                 f"view {px.view_index} (0..{size - 1})")
                  for axis, value, size in (("u", px.u, intr.width), ("v", px.v, intr.height))
                  if value >= size]
    if violations:
        raise InvalidArgumentError(violations)


def unmatched_target(request: grasp_pb2.PlanGraspRequest) -> str:
    """The part of an empty scene's reason that tells the target matched nothing."""
    kind = request.target.WhichOneof("target") if request.HasField("target") else None
    if kind == "instance_id":
        return f"; nothing to match target.instance_id {request.target.instance_id} against"
    if kind == "pixel":
        return "; nothing to match target.pixel against"
    return ""


def empty_reason(*, hand: str, n_cgrs: int, cgr_source: str, interface_types: Sequence[str],
                 constraint_types: Sequence[str], stats: mapper_pb2.MapStats,
                 obstacles: str) -> str:
    """Why the mapper returned no grasp, from what it was given and its own counts."""
    if n_cgrs == 0:
        return f"no contact grasp to map: {cgr_source}"
    if interface_types and constraint_types and not set(interface_types) & set(constraint_types):
        return (f"no grasp type left: interface.grasp_types {list(interface_types)} and "
                f"constraints.grasp_types {list(constraint_types)} have none in common")
    n, cons, coll = stats.generated, stats.rejected_constraints, stats.rejected_collision
    if n == 0:
        return (f"no candidate: none of the {n_cgrs} contact grasps has a width inside a grasp "
                f"type of hand '{hand}'")
    if cons >= n:
        return (f"every candidate ({n} of {n}) was rejected by the constraints (grasp types, "
                "width range or approach cone)")
    if cons + coll >= n:
        by_cons = f"{cons} by the constraints, " if cons else ""
        return (f"no collision-free grasp: of {n} candidates, {by_cons}{coll} collide with "
                f"{obstacles} or would lose contact with the object")
    return f"no grasp for hand '{hand}' ({n} candidates generated)"


def n_cgrs(iface: types_pb2.GraspInterface) -> int:
    shape = iface.cgrs.contact_points_m.shape
    return int(shape[0]) if len(shape) else 0


def rename_fields(violations: Sequence[FieldViolation], renames: Mapping[str, str], *,
                  collapse: bool = False) -> list[FieldViolation]:
    """Violations with a backend's field prefix replaced by the client's name for it.

    ``collapse``: the whole field becomes the new name (an uploaded part has no sub-fields)
    and the rest of the path moves into the description."""
    out = []
    for v in violations:
        for old, new in renames.items():
            if v.field == old or v.field.startswith((f"{old}.", f"{old}[")):
                rest = v.field[len(old):].lstrip(".")
                if collapse:
                    v = FieldViolation(new, f"{rest}: {v.description}" if rest else v.description)
                else:
                    v = FieldViolation(new + v.field[len(old):], v.description)
                break
        out.append(v)
    return out
