"""The coupled model as named Exudyn items (docs/exudyn.md has the item table).

Plane and signs: Exudyn's x-y plane is the vehicle's side view, x forward (direction of travel),
y UP. The model's z is positive DOWN, so a body's Exudyn displacement is y = -z; its rotation
theta (counter-clockwise about Exudyn's z axis, which lifts a point ahead) is the model's pitch
beta (nose-up). The vehicle does not advance in Exudyn's frame: the track window moves under it.

* Car body, bogie frames, motors: ``NodeRigidBody2D`` + ``ObjectRigidBody2D`` (x, y, theta).
  No item acts horizontally (springs and loads are vertical), so x stays exactly zero, and the
  system stays an ODE (no Lagrange multipliers in the iteration matrix); a soft spring to ground
  on x that never carries a force makes the static Jacobian regular (SolveStatic).
* Wheelsets (bounce only in the model): ``Node1D`` + ``ObjectMass1D`` moving along y.
* Reference configuration: the static equilibrium. Each body node's reference coordinates are
  its equilibrium position and pitch (y = drawing height - z0, theta = beta0), its initial
  displacements zero: a marker, a body or a spring a user adds from reference positions sits
  where the vehicle stands and starts unloaded (docs/exudyn.md, "Extending the model").
* Suspension elements: ``MarkerBodyPosition`` markers at each element's attachment points
  (``<element>_upper``, ``<element>_lower``) and, with the default ``kinematics="exact"``, an
  ``ObjectConnectorCartesianSpringDamper`` between them (stiffness and damping on y only, the
  offset its unloaded length): geometrically exact, it differs from the model's small-angle
  kinematics by O(pitch^2). ``kinematics="small-angle"`` is the model itself: one
  ``ObjectGenericODE2`` ``suspension`` holding the assembled K = sum k w w^T, C = sum c w w^T over
  the vehicle's nodes, w each element's elongation weights (z - x beta at each end).
* Flexible car body: its bending coordinates are a ``NodeGenericODE2`` (modal mass Mc each, an
  ``ObjectGenericODE2``), each mode's own stiffness and damping a
  ``ObjectConnectorCoordinateSpringDamper`` to ground. The secondary suspension then attaches to
  the deformed floor, a combination of rigid and modal coordinates that no marker provides: it
  joins the assembled ``suspension`` object (k w w^T, c w w^T over car body, bending and frame
  coordinates).
* Gravity ``LoadMassProportional``; rotor unbalance ``LoadForceVector`` with a user function.
* Track window: a user-force substructure (``TrackSubstructure``): generic ODE2 nodes and
  objects over the window's block-diagonal basis; the wheel-rail contact is an
  ``ObjectGenericODE2`` over [rail modes, wheelsets] whose forceVector is the Hertz contact at
  the moving wheel positions (set before every Newton residual by ExudynSystem, from Exudyn's
  current state) and whose Jacobian user function returns A^T diag(k_t) A. Both take the step
  from the time they are called at, so any solver call sees the right wheel positions.
"""
from __future__ import annotations

import numpy as np

from ...physics.parameters import GRAVITY
from ...physics.track import rail_modes
from ...physics.track_basis import shift_structured, shift_work
from ...physics.vehicle import (DRAWING_HEIGHTS, WHEEL_FRAME, bending_modes, body_index, body_kind,
                                body_positions, connectors, motor_positions, reduced_bodies)
from . import newton as kn

# Heights (m) of the body reference points above the wheel centres: they place the drawing
# only (every element acts vertically, so no force depends on them).
HEIGHT = DRAWING_HEIGHTS
# Frequency (Hz) of the soft springs holding the bodies' unloaded longitudinal coordinates (for
# SolveStatic): two decades below the model's lowest mode (0.66 Hz)
LONGITUDINAL_SUPPORT_HZ = 0.01


class TrackSubstructure:
    """The track window as Exudyn items, and the operations the solver needs on it.

    Generic over the window object (ballasted or slab): it uses only its basis (its
    ``groups``, ``GROUP_NAMES`` and ``group_positions``, diagonal ``mass``, block matrices
    ``K_blocks``/``C_blocks`` with ``block_entries``, the rank-2 part ``rank2()``, ``kw``, ``cw``,
    ``to_structured``, ``K()``, ``C()``, ``inverse(a0, a1)``, the shift maps ``S_rail`` and
    ``S_dst``), its sizes ``NM``/``N``, its length ``L`` and ``mode_scale`` for the rail modes.
    """

    def __init__(self, exu, mbs, trk, u0, items):
        from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2
        self.trk = trk
        b = self.basis = trk.basis
        self.NM = trk.NM
        # one node per non-empty group of the structured coordinates (a slab window on a rigid
        # base has no third group)
        parts = [(name, size) for name, size in zip(b.GROUP_NAMES, b.groups) if size > 0]
        self.sizes = tuple(size for _, size in parts)
        u0s = b.to_structured(u0)
        self.nodes, start = [], 0
        for name, size in parts:
            sl = slice(start, start + size)
            start += size
            self.nodes.append(mbs.AddNode(NodeGenericODE2(
                name=name, numberOfODE2Coordinates=size, referenceCoordinates=[0.0] * size,
                initialCoordinates=list(u0s[sl]), initialCoordinates_t=[0.0] * size)))
            items[name] = self.nodes[-1]
        n = b.n
        items["track"] = mbs.AddObject(ObjectGenericODE2(
            name="track", nodeNumbers=self.nodes,
            massMatrix=_triplets(exu, np.arange(n), np.arange(n), b.mass, n),
            stiffnessMatrix=_triplets(exu, *b.block_entries(b.K_blocks), n),
            dampingMatrix=_triplets(exu, *b.block_entries(b.C_blocks), n),
            jacobianUserFunction=linear_jacobian(exu, n, sparse=True)))
        if b.kw != 0.0 or b.cw != 0.0:       # the ballast shear chain's rank-2 part
            UU = b.rank2()
            # dense: its 60 x 60 product costs less per residual than the same as triplets
            items["ballast_shear_rank2"] = mbs.AddObject(ObjectGenericODE2(
                name="ballast_shear_rank2", nodeNumbers=[self.nodes[2]],
                massMatrix=_triplets(exu, [], [], [], UU.shape[0]),
                stiffnessMatrix=-b.kw * UU, dampingMatrix=-b.cw * UU,
                jacobianUserFunction=linear_jacobian(exu, UU.shape[0], sparse=False)))
        self._pos = (np.arange(self.NM),) + b.group_positions
        self._shift_work = shift_work(b.S_rail, b.S_dst)

    def ltg(self, mbs) -> np.ndarray:
        """Global ODE2 indices of the structured track coordinates."""
        return np.concatenate([mbs.GetNodeODE2Index(nd) + np.arange(s, dtype=np.int64)
                               for nd, s in zip(self.nodes, self.sizes)])

    def iteration_matrix(self, h, beta, gamma) -> np.ndarray:
        b = self.basis
        return np.diag(b.mass) + gamma * h * b.C() + beta * h * h * b.K()

    def inverse(self, a0, a1):
        return self.basis.inverse(a0, a1)

    def shift(self, q, v, a):
        """Move the window by one sleeper spacing: structured state arrays, in place."""
        shift_structured(*self._pos, self.basis.S_rail, self.basis.S_dst, q, v, a, self._shift_work)

    def modes(self, xi, out=None) -> np.ndarray:
        """Rail mode shapes (len(xi), NM) at window positions xi (m)."""
        xi = np.atleast_1d(xi)
        Z = np.empty((xi.size, self.NM)) if out is None else out
        rail_modes(xi, self.trk.L, self.trk.mode_scale, Z, np.arange(self.NM))
        return Z


def linear_jacobian(exu, n: int, sparse: bool):
    """The jacobianUserFunction of a linear ObjectGenericODE2 (n coordinates): the Jacobian
    beyond its own stiffness and damping matrices, which is none. Exudyn adds an object's K and
    C to the Jacobian itself when the object has this function; without it, it differentiates
    the object numerically (one residual per coordinate: 300 for the ballasted window, 2.3-3.8
    ms per Jacobian instead of 0.3 ms, and 1.7e-10 off the matrices). The zero comes in the
    matrices' own format (sparse triplets or dense), as Exudyn requires."""
    zero = _triplets(exu, [], [], [], n) if sparse else np.zeros((n, n))

    def jacobian(mbs_, t, item, q, q_t, factor_ode2, factor_ode2_t):
        return zero
    return jacobian


def _triplets(exu, rows, cols, values, n):
    """Sparse (n, n) MatrixContainer from (row, column, value) triplets."""
    mc = exu.MatrixContainer()
    mc.SetWithSparseMatrix(np.column_stack([rows, cols, values]) if len(values) else [], n, n)
    return mc


class ModelItems:
    """Builds the items of one coupled model into ``mbs``; keeps what the solver needs.

    ``coord_map``: for each vehicle coordinate q_i of the model (``vehicle.names``), the node and
    the node coordinate holding it and the sign; model = sign * Exudyn displacement + offset
    (``coord_offset``: the equilibrium value for body coordinates, whose reference it is).
    """

    def __init__(self, exu, mbs, model, kinematics: str = "exact", contact: str = "object"):
        self.exu, self.mbs, self.model = exu, mbs, model
        self.kinematics = kinematics
        self.contact = contact
        self.contact_connectors = []    # the wheel-rail connectors (contact="connector")
        self.p = model.scenario.params
        self.h = model.scenario.dt
        self.items: dict[str, int] = {}
        self.names = list(model.vehicle.names)                  # the vehicle coordinates q
        self.remaining = {b for b, _ in model.vehicle.nodes}    # the bodies the motor option keeps
        self.body_x = body_positions(self.p, rotors=True)
        self.body_item: dict[str, int] = {}
        self.coord_map: dict[str, tuple[int, int, float]] = {}
        self.node_size: dict[int, int] = {}
        self.coord_offset: dict[str, float] = {}    # model = sign * Exudyn + offset
        self.graphics: dict = {}                     # Python drawing functions, by item name
        self.symbolic = []          # Exudyn's symbolic user functions: kept alive with the items
        self._rigid = []            # (name, node, mass kg) of the rigid bodies
        self._excitation = {}       # time-dependent loads (the unbalance): load -> user function
        # the order of the items is the order of the ODE2 coordinates: keep it
        self._add_ground()
        for body in reduced_bodies(self.p, model.vehicle):
            self._add_body(body)
        self._add_bending()
        self._add_suspension(kinematics)
        self._add_preloads()
        self._add_unbalance()
        self._add_track()
        if self.has_contact:
            if contact == "connector":
                self._add_contact_connectors()
            else:
                self._add_contact()
            self._add_rail_graphics()
        self._add_longitudinal_supports()
        self.load_step(0)

    # --- bodies: reference = the static equilibrium, initial displacements zero -------------
    def _add_ground(self):
        from exudyn.itemInterface import ObjectGround, VObjectGround
        import exudyn.graphics as gfx
        p = self.p
        self.items["ground"] = self.mbs.AddObject(ObjectGround(
            name="ground", visualization=VObjectGround(graphicsData=[
                gfx.Lines([[-p.Lcar, -p.R, 0], [p.Lcar, -p.R, 0]], color=gfx.color.grey)])))

    def _add_body(self, body):
        """A body (vehicle.reduced_bodies: a lumped motor's mass is in its frame) with its
        gravity load, its node's reference at the static equilibrium."""
        from exudyn.itemInterface import LoadMassProportional, MarkerBodyMass
        iz = self.names.index(self.model.vehicle.coords[body.z])
        z0 = float(self.model.q0[iz])
        add = self._add_wheelset if body.kind == "wheelset" else self._add_rigid_body
        nd, ob = add(body, iz, z0, HEIGHT[body.kind] + self.p.R)
        self.coord_offset[self.names[iz]] = z0
        items = self.items
        items[body.name] = ob
        items[f"{body.name}_node"] = nd
        self.body_item[body.name] = ob
        mm = self.mbs.AddMarker(MarkerBodyMass(name=f"{body.name}_mass", bodyNumber=ob))
        items[f"gravity_{body.name}"] = self.mbs.AddLoad(LoadMassProportional(
            name=f"gravity_{body.name}", markerNumber=mm, loadVector=[0.0, -GRAVITY, 0.0]))

    def _add_wheelset(self, body, iz: int, z0: float, y_ref: float):
        """A wheelset (bounce only): a Node1D along y; its static z0 (m) is the reference and
        y_ref (m) the unloaded height of its centre. Returns (node, object)."""
        from exudyn.itemInterface import Node1D, ObjectMass1D, VObjectMass1D
        import exudyn.graphics as gfx
        nd = self.mbs.AddNode(Node1D(name=f"{body.name}_node", referenceCoordinates=[-z0],
                                     initialCoordinates=[0.0], initialVelocities=[0.0]))
        ob = self.mbs.AddObject(ObjectMass1D(
            name=body.name, nodeNumber=nd, mass=body.mass,
            referencePosition=[self.body_x[body.name], y_ref, 0.0],
            referenceRotation=[[0, -1, 0], [1, 0, 0], [0, 0, 1]],     # local x -> global y
            visualization=VObjectMass1D(graphicsData=[
                gfx.Circle(radius=self.p.R, color=gfx.color.darkgrey)])))
        self.coord_map[self.names[iz]] = (nd, 0, -1.0)
        self.node_size[nd] = 1
        return nd, ob

    def _add_rigid_body(self, body, iz: int, z0: float, y_ref: float):
        """A body with bounce and pitch: a NodeRigidBody2D whose reference is the static height
        y_ref - z0 (m) and pitch beta0 (rad). Returns (node, object)."""
        from exudyn.itemInterface import NodeRigidBody2D, ObjectRigidBody2D, VObjectRigidBody2D
        import exudyn.graphics as gfx
        ib = self.names.index(self.model.vehicle.coords[body.beta])
        beta0 = float(self.model.q0[ib])
        nd = self.mbs.AddNode(NodeRigidBody2D(
            name=f"{body.name}_node", referenceCoordinates=[self.body_x[body.name], y_ref - z0, beta0],
            initialCoordinates=[0.0, 0.0, 0.0], initialVelocities=[0.0, 0.0, 0.0]))
        ob = self.mbs.AddObject(ObjectRigidBody2D(
            name=body.name, nodeNumber=nd, mass=body.mass, inertia=body.inertia,
            visualization=VObjectRigidBody2D(graphicsData=[
                gfx.Brick(size=self._box(self.p, body.kind), color=_COLOR[body.kind])])))
        self.coord_map[self.names[iz]] = (nd, 1, -1.0)
        self.node_size[nd] = 3
        self.coord_map[self.names[ib]] = (nd, 2, 1.0)
        self.coord_offset[self.names[ib]] = beta0
        self._rigid.append((body.name, nd, body.mass))
        return nd, ob

    def _add_bending(self):
        """A flexible car body's bending coordinates: one generic node and object (modal mass
        Mc each). They are modal coordinates, not positions: they start at their static values,
        reference 0. Then the ground coordinate the modes' own springs pull against."""
        from exudyn.itemInterface import (MarkerNodeCoordinate, NodeGenericODE2, NodePointGround,
                                          ObjectGenericODE2)
        mbs, q0 = self.mbs, self.model.q0
        bend = bending_modes(self.names)        # (index in q, mode number k)
        self.bending_node = None
        self._bending_coordinate = {k: j for j, (_, k) in enumerate(bend)}   # k -> node coordinate
        if bend:
            nb = len(bend)
            nd = mbs.AddNode(NodeGenericODE2(
                name="carbody_bending_node", numberOfODE2Coordinates=nb, referenceCoordinates=[0.0] * nb,
                initialCoordinates=[-q0[i] for i, _ in bend], initialCoordinates_t=[0.0] * nb))
            self.bending_node = self.items["carbody_bending_node"] = nd
            self.node_size[nd] = nb
            self.items["carbody_bending"] = mbs.AddObject(ObjectGenericODE2(
                name="carbody_bending", nodeNumbers=[nd], massMatrix=self.p.Mc * np.eye(nb),
                jacobianUserFunction=linear_jacobian(self.exu, nb, sparse=False)))
            for j, (i, _) in enumerate(bend):
                self.coord_map[self.names[i]] = (nd, j, -1.0)
        gnode = mbs.AddNode(NodePointGround(name="ground_node"))
        self._ground_coord = mbs.AddMarker(MarkerNodeCoordinate(
            name="ground_coordinate", nodeNumber=gnode, coordinate=0))

    def _add_longitudinal_supports(self):
        """A soft spring to ground on each rigid body's longitudinal coordinate x, which no item
        of the model loads: it never carries a force (x stays exactly 0, so the dynamic results
        are those without it) but makes the static Jacobian regular (Exudyn's SolveStatic
        stops on a singular one). Its frequency LONGITUDINAL_SUPPORT_HZ lies far below every
        mode of the model. Added last: the items before it keep their order and numbers."""
        from exudyn.itemInterface import MarkerNodeCoordinate, ObjectConnectorCoordinateSpringDamper
        mbs = self.mbs
        for body, nd, mass in self._rigid:
            mk = self.items[f"{body}_x_coordinate"] = mbs.AddMarker(MarkerNodeCoordinate(
                name=f"{body}_x_coordinate", nodeNumber=nd, coordinate=0))
            self.items[f"{body}_x_support"] = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
                name=f"{body}_x_support", markerNumbers=[self._ground_coord, mk],
                stiffness=mass * (2 * np.pi * LONGITUDINAL_SUPPORT_HZ) ** 2, damping=0.0))

    # --- suspension -------------------------------------------------------------------------
    def _add_suspension(self, kinematics: str):
        """The elements the motor option keeps: a bending mode's own spring to ground; every
        other element as markers at its ends and a Cartesian spring-damper between them, or,
        with small-angle kinematics or on a flexible car body's floor, a part of the one
        assembled ``suspension`` object."""
        veh = self.model.vehicle
        active = {c.name: c for c in veh.connectors}
        matrix_elements = []        # (connector, (lower marker, upper marker)) held as K, C
        for con in connectors(self.p, veh.coords):
            if con.name not in active:
                continue
            if con.kind == "carbody_bending":
                self._add_bending_spring(con)
                continue
            (upper, xu), (lower, xl) = con.ends
            m_up, y_up = self._marker(upper, xu, f"{con.name}_upper")
            m_lo, y_lo = self._marker(lower, xl, f"{con.name}_lower")
            self.items[f"{con.name}_upper"], self.items[f"{con.name}_lower"] = m_up, m_lo
            on_floor = self.bending_node is not None and "carbody" in (upper, lower)
            if kinematics == "small-angle" or on_floor:
                matrix_elements.append((active[con.name], (m_lo, m_up)))
            else:
                self._add_spring_damper(con, m_lo, m_up, y_up - y_lo)
        if matrix_elements:
            self.items["suspension"] = self._matrix_suspension(matrix_elements)

    def _add_bending_spring(self, con):
        """Bending mode k's own stiffness and damping (con.k N/m, con.c N s/m on its modal
        coordinate), a coordinate spring-damper to ground."""
        from exudyn.itemInterface import MarkerNodeCoordinate, ObjectConnectorCoordinateSpringDamper
        k = con.index
        mk = self.mbs.AddMarker(MarkerNodeCoordinate(
            name=f"carbody_bending{k}_coordinate", nodeNumber=self.bending_node,
            coordinate=self._bending_coordinate[k]))
        self.items[con.name] = self.mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
            name=con.name, markerNumbers=[self._ground_coord, mk], stiffness=con.k, damping=con.c))

    def _add_spring_damper(self, con, m_lo: int, m_up: int, length: float):
        """A Cartesian spring-damper acting on y between markers [lower, upper]: Exudyn's force
        k (y_upper - y_lower - offset) pulls the markers together; offset = the unloaded
        distance ``length`` (m), so the equilibrium preload is the model's static elongation."""
        from exudyn.itemInterface import (ObjectConnectorCartesianSpringDamper,
                                          VObjectConnectorCartesianSpringDamper)
        self.items[con.name] = self.mbs.AddObject(ObjectConnectorCartesianSpringDamper(
            name=con.name, markerNumbers=[m_lo, m_up], stiffness=[0.0, con.k, 0.0],
            damping=[0.0, con.c, 0.0], offset=[0.0, length, 0.0],
            visualization=VObjectConnectorCartesianSpringDamper(drawSize=0.06)))

    def _add_preloads(self):
        """The drive couplings aligned at the static ride height (vehicle.coupling_alignment):
        their preload (N), a constant force pair at the coupling's ends (z down: y = -z)."""
        from exudyn.itemInterface import LoadForceVector
        veh = self.model.vehicle
        ends = {c.name: c.ends for c in connectors(self.p, veh.coords)}
        for name, force in veh.preloads:
            (upper, xu), (lower, xl) = ends[name]
            for end, x, fy in ((upper, xu, -force), (lower, xl, force)):
                m, _ = self._marker(end, x)
                if m is not None:
                    self.items[f"{name}_preload_{end}"] = self.mbs.AddLoad(LoadForceVector(
                        name=f"{name}_preload_{end}", markerNumber=m, loadVector=[0.0, fy, 0.0]))

    def _add_unbalance(self):
        """The rotor unbalance: a vertical force F_u cos(w t) (N) at each motor's (or separate
        rotor's) centre, recorded as a symbolic user function where this Exudyn can."""
        from exudyn.itemInterface import LoadForceVector
        model, exu = self.model, self.exu
        F, omega = model.unbalance, model.scenario.omega
        if F == 0.0:
            return

        def unbalance(mbs_, t, load):
            return [0.0, -F * np.cos(omega * t), 0.0]

        def unbalance_symbolic(mbs_, t, load):
            return [0.0, -F * exu.symbolic.cos(omega * t), 0.0]
        carrier = "rotor" if model.scenario.motor_rotor == "separate" else "motor"   # where it acts
        for i in range(1, 5):
            m, _ = self._marker(f"{carrier}{i}", 0.0)
            load = self.items[f"unbalance_motor{i}"] = self.mbs.AddLoad(LoadForceVector(
                name=f"unbalance_motor{i}", markerNumber=m, loadVector=[0.0, 0.0, 0.0],
                loadVectorUserFunction=unbalance))
            self._excitation[load] = self._make_symbolic(load, unbalance_symbolic) or unbalance

    # --- track substructure -------------------------------------------------------------------
    def _add_track(self):
        """The track window's items (none on a rigid track) and the per-step contact data."""
        model = self.model
        self.track = None
        if model.track is not None:
            self.track = TrackSubstructure(self.exu, self.mbs, model.track, model.u0, self.items)
        self.NM = self.track.NM if self.track is not None else 0
        self.has_contact = model.has_contact
        self.cache = {"k": -1, "Z": np.zeros((4, self.NM)), "zv": np.zeros(4)}
        # load_contact's window arguments: length (m), rail mode amplitude, the modes' order
        self._window = ((model.track.L, model.track.mode_scale) if model.track is not None
                        else (1.0, 0.0)) + (np.arange(self.NM, dtype=np.int64),)
        # jacobian: the contact's Jacobian returned (off on the accelerated path); static: a
        # static solve is running (its load-step "time" is no step: the contact data of t = 0)
        self.mode = {"jacobian": True, "static": False}
        self.wheel_z0 = np.zeros(4)

    def _make_symbolic(self, load, function):
        """Replace a load's Python user function by Exudyn's symbolic recording of ``function``
        (evaluated in C++, no Python call per residual: 4 loads x 2 residuals per step). If
        this Exudyn cannot record it, the Python function stays."""
        try:
            from exudyn.utilities import CreateSymbolicUserFunction
            recording = CreateSymbolicUserFunction(self.mbs, function, "loadVectorUserFunction", load)
            self.mbs.SetLoadParameter(load, "loadVectorUserFunction", recording)
        except Exception:       # pragma: no cover - depends on the Exudyn build
            return None
        self.symbolic.append(recording)
        return recording

    # --- geometry ---------------------------------------------------------------------------
    @staticmethod
    def _box(p, kind):
        return {"carbody": [p.Lcar, 1.2, 1.0], "frame": [2 * p.Lt + 0.8, 0.25, 0.5],
                "motor": [0.7, 0.45, 0.4], "rotor": [2 * p.Lbr, 2 * p.Rr, 0.3]}[kind]

    def _host(self, body, x):
        """(body that carries the point, local x offset): a lumped motor's point lies on its frame."""
        if body in self.remaining:
            return body, x
        if self.model.scenario.motor == "lumped" and body_kind(body) == "motor":
            i = body_index(body)
            return f"frame{WHEEL_FRAME[i - 1]}", motor_positions(self.p)[i - 1] + x
        return None, self.body_x[body] + x        # held fixed: a point on the ground

    def _marker(self, body, x, name: str = ""):
        """A position marker at offset x (m) ahead of a body's centre, on the body that carries
        the point, and the height (m) of the point in the unloaded vehicle (z = 0, beta = 0).
        The marker turns with its body from the static pitch on, like every marker a user adds
        (the static pitches are below 3e-4 rad: the lever arms differ from x by < 1e-7)."""
        from exudyn.itemInterface import MarkerBodyPosition
        host, xl = self._host(body, x)
        if host is None:
            y = HEIGHT[body_kind(body)] + self.p.R
            return self.mbs.AddMarker(MarkerBodyPosition(
                name=name, bodyNumber=self.items["ground"], localPosition=[xl, y, 0.0])), y
        return (self.mbs.AddMarker(MarkerBodyPosition(
            name=name, bodyNumber=self.body_item[host], localPosition=[xl, 0.0, 0.0])),
            HEIGHT[body_kind(host)] + self.p.R)

    def _matrix_suspension(self, elements):
        """One ``ObjectGenericODE2`` holding sum k w w^T and sum c w w^T of the elements (small-
        angle kinematics, or a flexible car body's floor) over the nodes they join, drawn as a
        line between each element's markers by one graphics function."""
        from exudyn.itemInterface import ObjectGenericODE2, VObjectGenericODE2
        import exudyn.graphics as gfx
        exu = self.exu
        names = list(self.model.vehicle.names)
        nodes = []
        for con, _ in elements:
            for n in names:
                nd = self.coord_map[n][0]
                if con.w[names.index(n)] != 0.0 and nd not in nodes:
                    nodes.append(nd)
        start, off = 0, {}
        for nd in nodes:
            off[nd] = start
            start += self.node_size[nd]
        K, C, f = np.zeros((start, start)), np.zeros((start, start)), np.zeros(start)
        for con, _ in elements:
            w = np.zeros(start)
            e0 = 0.0    # elongation at zero Exudyn displacements (the static equilibrium)
            for i, n in enumerate(names):
                if con.w[i] == 0.0:
                    continue
                nd, j, s = self.coord_map[n]
                w[off[nd] + j] = s * con.w[i]
                e0 += con.w[i] * self.coord_offset.get(n, 0.0)
            K += con.k * np.outer(w, w)
            C += con.c * np.outer(w, w)
            f -= con.k * e0 * w
        markers = [m for _, m in elements]

        def draw(mbs_, item):
            cfg = exu.ConfigurationType.Visualization
            return [gfx.Lines([list(mbs_.GetMarkerOutput(m, exu.OutputVariableType.Position,
                                                         configuration=cfg)) for m in pair],
                              color=gfx.color.black) for pair in markers]
        self.graphics["suspension"] = draw
        self.matrix_elements = [con.name for con, _ in elements]
        return self.mbs.AddObject(ObjectGenericODE2(
            name="suspension", nodeNumbers=nodes, massMatrix=np.zeros((start, start)),
            stiffnessMatrix=K, dampingMatrix=C, forceVector=list(f),
            jacobianUserFunction=linear_jacobian(exu, start, sparse=False),
            visualization=VObjectGenericODE2(graphicsDataUserFunction=draw)))

    # --- contact ----------------------------------------------------------------------------
    def _add_contact(self):
        """The wheel-rail contact, one ObjectGenericODE2 over [rail modes, wheelsets] (module
        docstring); its force and Jacobian read the per-step data of ``cache``."""
        from exudyn.itemInterface import ObjectGenericODE2
        exu, mbs, veh = self.exu, self.mbs, self.model.vehicle
        nodes = ([self.track.nodes[0]] if self.track is not None else [])
        wheel_names = [veh.names[int(np.argmax(row))] for row in veh.wheel]
        for n in wheel_names:
            nodes.append(self.coord_map[n][0])
        NM = self.NM
        self.w_loc = np.arange(NM, NM + 4, dtype=np.int64)
        self.wsign = np.array([self.coord_map[n][2] for n in wheel_names])
        # the wheel coordinates are displacements from the equilibrium: the compression
        # s x_w - zv - Z u gets the wheels' static z0 through zv (load_step)
        self.wheel_z0 = np.array([self.coord_offset.get(n, 0.0) for n in wheel_names])
        self.r_loc = np.arange(NM, dtype=np.int64)
        self.wheel_names = wheel_names
        n_int = NM + 4
        G, cache, mode = self.model.G, self.cache, self.mode
        w_loc, wsign, r_loc = self.w_loc, self.wsign, self.r_loc
        zero = _triplets(exu, [], [], [], n_int)      # no entries: the pattern stays sparse
        at = self.at

        def force(mbs_, t, item, q, q_t):
            """The contact force as an Exudyn force user function would give it (the object
            holds it as its forceVector instead; ExudynSystem sets it before every residual)."""
            at(t)
            return kn.contact_force(np.asarray(q, dtype=float), w_loc, wsign, r_loc, cache["zv"],
                                    cache["Z"], G)
        self.contact_force = force

        def jacobian(mbs_, t, item, q, q_t, f_ode2, f_ode2_t):
            if not mode["jacobian"]:
                return zero     # the accelerated update applies the contact exactly
            at(t)
            return kn.contact_jacobian(np.asarray(q, dtype=float), w_loc, wsign, r_loc,
                                       cache["zv"], cache["Z"], G, f_ode2)

        self.items["wheel_rail_contact"] = mbs.AddObject(ObjectGenericODE2(
            name="wheel_rail_contact", nodeNumbers=nodes,
            massMatrix=_triplets(exu, [], [], [], n_int), forceVector=[0.0] * n_int,
            jacobianUserFunction=jacobian))

    def _add_contact_connectors(self):
        """The wheel-rail contact as Exudyn connectors (contact="connector"): a node
        ``rail_contact_points`` with the rail's Exudyn displacement under each wheel (y up,
        v_w = -sum_k Z[w, k] u_k), tied to the rail modes by one ``ObjectConnectorCoordinateVector``
        ``rail_contact_constraint`` (Z v-row weights: the mode shapes under the wheels, set per
        step), and per wheel an ``ObjectConnectorCoordinateSpringDamper`` ``wheel_rail<w>``
        between the wheel's coordinate and v_w whose spring force user function is the Hertz
        law of the compression delta_w = v_w - y_w - zv_w (its offset zv_w, the irregularity
        minus the wheel's static height, set per step). Exudyn's constraint makes the rail take
        -Z^T P; the connectors have Force sensors."""
        from exudyn.itemInterface import (MarkerNodeCoordinate, MarkerNodeCoordinates,
                                          NodeGenericODE2, ObjectConnectorCoordinateSpringDamper,
                                          ObjectConnectorCoordinateVector)
        from ...physics.contact import hertz_force
        mbs, veh, items = self.mbs, self.model.vehicle, self.items
        if self.track is None:
            raise ValueError('contact="connector" needs a track window (a flexible track); '
                             'the rigid track has no rail coordinates to connect to')
        wheel_names = [veh.names[int(np.argmax(row))] for row in veh.wheel]
        self.wsign = np.array([self.coord_map[n][2] for n in wheel_names])
        if np.any(self.wsign != -1.0):
            raise ValueError("the wheel coordinates must point up (Exudyn y) for the connectors")
        self.wheel_z0 = np.array([self.coord_offset.get(n, 0.0) for n in wheel_names])
        self.wheel_names = wheel_names
        NM = self.NM
        self.w_loc = np.arange(NM, NM + 4, dtype=np.int64)
        self.r_loc = np.arange(NM, dtype=np.int64)
        # the rail under the wheels at the initial state: the constraint holds from t = 0
        self.load_step(0)
        u_rail0 = np.asarray(mbs.GetNodeParameter(self.track.nodes[0], "initialCoordinates"))
        v0 = -(self.cache["Z"] @ u_rail0)
        nd = mbs.AddNode(NodeGenericODE2(name="rail_contact_points", numberOfODE2Coordinates=4,
                                         referenceCoordinates=[0.0] * 4,
                                         initialCoordinates=list(v0),
                                         initialCoordinates_t=[0.0] * 4))
        items["rail_contact_points"] = nd
        m_rail = mbs.AddMarker(MarkerNodeCoordinates(name="rail_modes_coordinates",
                                                     nodeNumber=self.track.nodes[0]))
        m_pts = mbs.AddMarker(MarkerNodeCoordinates(name="rail_contact_points_coordinates",
                                                    nodeNumber=nd))
        items["rail_modes_coordinates"], items["rail_contact_points_coordinates"] = m_rail, m_pts
        # Exudyn's constraint S0 u - S1 v = 0 with S0 = Z (set per step), S1 = -I: v = -Z u
        items["rail_contact_constraint"] = mbs.AddObject(ObjectConnectorCoordinateVector(
            name="rail_contact_constraint", markerNumbers=[m_rail, m_pts],
            scalingMarker0=self.cache["Z"].copy(), scalingMarker1=-np.eye(4)))
        G = self.model.G

        def hertz(mbs_, t, item, deltaL, deltaL_t, stiffness, damping, offset):
            return hertz_force(deltaL - offset, G)
        self.contact_spring = hertz
        for w, n in enumerate(wheel_names):
            nd_w, j, _ = self.coord_map[n]
            m_w = mbs.AddMarker(MarkerNodeCoordinate(name=f"{n}_contact_coordinate",
                                                     nodeNumber=nd_w, coordinate=j))
            m_v = mbs.AddMarker(MarkerNodeCoordinate(name=f"rail_contact_point{w + 1}",
                                                     nodeNumber=nd, coordinate=w))
            items[f"{n}_contact_coordinate"], items[f"rail_contact_point{w + 1}"] = m_w, m_v
            con = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
                name=f"wheel_rail{w + 1}", markerNumbers=[m_w, m_v],
                offset=float(self.cache["zv"][w]), springForceUserFunction=hertz))
            items[f"wheel_rail{w + 1}"] = con
            self.contact_connectors.append(con)

    def _push_contact_data(self):
        """The step's mode shapes under the wheels and compression offsets into the connector
        items (contact="connector")."""
        mbs, c = self.mbs, self.cache
        mbs.SetObjectParameter(self.items["rail_contact_constraint"], "scalingMarker0", c["Z"])
        for con, zv in zip(self.contact_connectors, c["zv"]):
            mbs.SetObjectParameter(con, "offset", float(zv))

    def _add_rail_graphics(self):
        """The rail drawn as its deflected line under the window, at the scale of the bodies,
        from the state being shown (its time gives the window's position)."""
        from exudyn.itemInterface import ObjectGround, VObjectGround
        import exudyn.graphics as gfx
        exu, mbs, model, p = self.exu, self.mbs, self.model, self.p
        x_lead = self.body_x["wheelset1"]
        state = {"ltg": None}
        xs = np.linspace(0.0, model.track.L, 200) if self.track is not None else None
        n_steps = model.xi.shape[0] - 1

        def draw(mbs_, item):
            cfg = exu.ConfigurationType.Visualization
            if self.track is None:
                return [gfx.Lines([[-p.Lcar, 0, 0], [p.Lcar, 0, 0]], color=gfx.color.black)]
            if state["ltg"] is None:
                state["ltg"] = self.track.ltg(mbs_)[:self.NM]
            k = min(max(int(round(mbs_.systemData.GetTime(cfg) / self.h)), 0), n_steps)
            u = np.asarray(mbs_.systemData.GetODE2Coordinates(configuration=cfg))[state["ltg"]]
            z = self.track.modes(xs) @ u
            x0 = x_lead - model.xi[k, 0]
            return [gfx.Lines([[x0 + x, -zz, 0.0] for x, zz in zip(xs, z)], color=gfx.color.black)]

        self.rail_graphics = self.graphics["rail_line"] = draw
        self.items["rail_line"] = mbs.AddObject(ObjectGround(
            name="rail_line", visualization=VObjectGround(graphicsDataUserFunction=draw)))

    def set_static(self, static: bool) -> None:
        """Prepare the items for a static solve (True: the contact data of t = 0, the
        time-dependent loads off, since a static solver's load-step time is no time of the
        scenario) or a dynamic one (False: as built)."""
        if static == self.mode["static"]:
            return
        self.mode["static"] = static
        for load, function in self._excitation.items():
            self.mbs.SetLoadParameter(load, "loadVectorUserFunction", 0 if static else function)

    def step_of(self, t: float) -> int:
        """The step k whose end time is t (s); a time between steps or past the scenario is an
        error (the settings were changed to another step size or end time)."""
        k = int(round(t / self.h))
        n = self.model.xi.shape[0] - 1
        if abs(t - k * self.h) > 1e-6 * self.h or not 0 <= k <= n:
            raise ValueError(
                f"the Exudyn model of this scenario runs at dt = {self.h:g} s from 0 to "
                f"{n * self.h:g} s (its track window, wheel positions and irregularity are "
                f"given per step); the solver asked for t = {t:.9g} s: keep "
                "timeIntegration.numberOfSteps and endTime of system.settings, or build the "
                "system from a Scenario with the dt and duration wanted")
        return k

    def at(self, t: float) -> None:
        """Make the contact data those of time t (a step end; t = 0 in a static solve)."""
        if self.mode["static"]:
            t = 0.0
        if t != self.cache.get("t"):
            self.load_step(self.step_of(t))
            self.cache["t"] = t

    def load_step(self, k: int):
        """Cache the time-dependent contact data of step k (the end of the step being solved),
        in place: the arrays of ``cache`` are the same from step to step (read them at the
        step, copy what is kept)."""
        m, c = self.model, self.cache
        kn.load_contact(m.xi[k], m.zv[k], self.wheel_z0, *self._window, c["Z"], c["zv"])
        c["k"] = k
        c["t"] = k * self.h
        if self.contact_connectors:
            self._push_contact_data()


_COLOR = {"carbody": [0.55, 0.7, 0.9, 1.0], "frame": [0.9, 0.6, 0.3, 1.0],
          "motor": [0.3, 0.75, 0.4, 1.0], "rotor": [0.8, 0.2, 0.2, 1.0]}
