"""Exudyn engine: the same coupled model built as an Exudyn multibody system.

* Each remaining vehicle body is a ``NodeGenericODE2`` (bounce, or bounce + pitch) with an
  ``ObjectGenericODE2`` holding its mass matrix and weight.
* Each suspension element (secondary, primary, Km1/Cm1, Km2/Cm2, bearing Kmb) is a massless
  ``ObjectGenericODE2`` connector over the one or two bodies it joins, with stiffness k w w^T and
  damping c w w^T from the connector's elongation weights (small-angle kinematics, exactly linear).
* The track window (modal rail, sleepers, ballast) is one ``ObjectGenericODE2`` substructure with
  its mass, stiffness and damping matrices.
* One interaction object over [track, wheelsets, unbalanced bodies] carries a Python force user
  function for the Hertz contact at the moving wheel positions and the rotor unbalance, with an
  analytic Jacobian. The mode shapes under the wheels, the irregularity and the unbalance phase
  are cached once per step in a pre-step function, which also moves the track window (state
  map on q, q_t, q_tt; exact with the Newmark option, see docs/exudyn-notes.md).
* Solved by Exudyn's implicit integrator, Newmark option (the scenario's beta and gamma), fixed
  step, modified Newton.
"""
from __future__ import annotations

import contextlib

import numpy as np

from ..contact import hertz_forces, hertz_stiffnesses
from ..errors import SolverError
from ..model import CoupledModel
from ..progress import progress_bar


@contextlib.contextmanager
def _quiet(exu):
    """Exudyn prints through its own console hook; switch it off for the run."""
    old = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        yield
    finally:
        exu.config.printToConsole = old


def _settings(exu, sc):
    s = exu.SimulationSettings()
    ti = s.timeIntegration
    ti.numberOfSteps = sc.steps
    ti.endTime = sc.steps * sc.dt
    ti.startTime = 0.0
    ti.verboseMode = 0
    ti.adaptiveStep = False
    ga = ti.generalizedAlpha
    ga.useNewmark = True
    ga.newmarkBeta = sc.newmark_beta
    ga.newmarkGamma = sc.newmark_gamma
    ga.computeInitialAccelerations = True
    ti.newton.useModifiedNewton = True
    ti.newton.relativeTolerance = 1e-10
    ti.newton.absoluteTolerance = 1e-10
    ti.newton.maxIterations = 30
    s.linearSolver.solverType = exu.LinearSolverType.EXUdense
    s.solution.file.write = False
    s.solution.sensors.active = False
    s.show.statistics = False
    s.show.computationTime = False
    s.staticSolver.verboseMode = 0
    return s


def solve(model: CoupledModel, progress: bool = True):
    """Integrate the coupled model in Exudyn. Returns (q, qd, qdd, P, zr) like the Newmark engine."""
    import exudyn as exu
    import exudyn.solver
    from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2

    exudyn.solver.solverCheckMemoryAllocationsThreshold = 10**18
    sc, veh, trk = model.scenario, model.vehicle, model.track
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()

    # --- vehicle bodies and suspension connectors ------------------------------------------
    node_of = {}     # q index -> (node number, local index)
    body_nodes = []
    for name, idx in veh.nodes:
        idx = list(idx)
        nd = mbs.AddNode(NodeGenericODE2(
            numberOfODE2Coordinates=len(idx), referenceCoordinates=[0.0] * len(idx),
            initialCoordinates=list(model.q0[idx]), initialCoordinates_t=[0.0] * len(idx)))
        sub = veh.M[np.ix_(idx, idx)]
        mbs.AddObject(ObjectGenericODE2(nodeNumbers=[nd], massMatrix=sub,
                                        forceVector=list(veh.f_gravity[idx])))
        body_nodes.append((nd, idx))
        for local, i in enumerate(idx):
            node_of[i] = (nd, local)
    for con in veh.connectors:
        nodes = [(nd, idx) for nd, idx in body_nodes if np.any(con.w[idx] != 0.0)]
        cols = [i for _, idx in nodes for i in idx]
        w = con.w[cols]
        n = len(cols)
        mbs.AddObject(ObjectGenericODE2(
            nodeNumbers=[nd for nd, _ in nodes], massMatrix=np.zeros((n, n)),
            stiffnessMatrix=con.k * np.outer(w, w), dampingMatrix=con.c * np.outer(w, w)))

    # --- track substructure -----------------------------------------------------------------
    NM = trk.NM if trk is not None else 0
    track_node = None
    if trk is not None:
        track_node = mbs.AddNode(NodeGenericODE2(
            numberOfODE2Coordinates=trk.n, referenceCoordinates=[0.0] * trk.n,
            initialCoordinates=list(model.u0), initialCoordinates_t=[0.0] * trk.n))
        mbs.AddObject(ObjectGenericODE2(nodeNumbers=[track_node], massMatrix=trk.M,
                                        stiffnessMatrix=trk.K, dampingMatrix=trk.C))

    # --- interaction object: Hertz contact + rotor unbalance -----------------------------------
    wheel_q = [int(np.argmax(row)) for row in veh.wheel] if model.has_contact else []
    unb_q = [i for i in range(veh.n) if veh.f_unbalance[i] != 0.0]
    inter_nodes, layout = [], []          # layout: q index (vehicle) or None (track) per coordinate
    if track_node is not None:
        inter_nodes.append(track_node)
        layout += [None] * trk.n
    for nd, idx in body_nodes:
        if any(i in wheel_q or i in unb_q for i in idx):
            inter_nodes.append(nd)
            layout += idx
    n_int = len(layout)
    pos = {i: k for k, i in enumerate(layout) if i is not None}
    w_loc = np.array([pos[i] for i in wheel_q], dtype=int)
    f_unb = np.zeros(n_int)
    for i in unb_q:
        f_unb[pos[i]] = model.unbalance * veh.f_unbalance[i]
    G = model.G
    cache = {"Z": np.zeros((4, NM)), "zv": np.zeros(4), "cos": 1.0, "shift_done": 0}

    def compressions(q):
        d = q[w_loc] - cache["zv"]
        if NM:
            d = d - cache["Z"] @ q[:NM]
        return d

    def force(mbs_, t, item, q, q_t):
        f = cache["cos"] * f_unb
        if w_loc.size:
            P = hertz_forces(compressions(np.asarray(q)), G)
            f = f.copy()
            f[w_loc] -= P
            if NM:
                f[:NM] += cache["Z"].T @ P
        return f

    def jacobian(mbs_, t, item, q, q_t, f_ode2, f_ode2_t):
        J = np.zeros((n_int, n_int))
        if w_loc.size:
            kt = hertz_stiffnesses(compressions(np.asarray(q)), G)
            A = np.zeros((4, n_int))           # d delta / d q
            A[np.arange(4), w_loc] = 1.0
            if NM:
                A[:, :NM] = -cache["Z"]
            B = -A                             # generalised direction of +P
            J = -(B.T * kt) @ A                # d(-f)/dq: Exudyn adds K and C itself
        return f_ode2 * J

    if n_int:
        mbs.AddObject(ObjectGenericODE2(nodeNumbers=inter_nodes, massMatrix=np.zeros((n_int, n_int)),
                                        forceUserFunction=force, jacobianUserFunction=jacobian))

    def load_step(k):
        if NM:
            cache["Z"] = trk.modes_at(model.xi[k])
        cache["zv"] = model.zv[k]
        cache["cos"] = np.cos(sc.omega * model.t[k])

    load_step(0)
    mbs.Assemble()
    sd = mbs.systemData
    veh_ltg = np.empty(veh.n, dtype=int)
    for nd, idx in body_nodes:
        veh_ltg[idx] = mbs.GetNodeODE2Index(nd) + np.arange(len(idx))
    trk_ltg = (mbs.GetNodeODE2Index(track_node) + np.arange(trk.n)) if trk is not None else None

    n = sc.steps
    out_q = np.empty((n + 1, veh.n)); out_v = np.empty_like(out_q); out_a = np.empty_like(out_q)
    out_P = np.zeros((n + 1, 4)); out_zr = np.zeros((n + 1, 4))
    step_of = lambda t: int(round(t / sc.dt))
    cfgs = (exu.ConfigurationType.Current, exu.ConfigurationType.StartOfStep)

    def pre_step(mbs_, t):
        k = step_of(t)
        if trk is not None and model.shifts[k] > cache["shift_done"]:
            for cfg in cfgs:
                for get, put in ((sd.GetODE2Coordinates, sd.SetODE2Coordinates),
                                 (sd.GetODE2Coordinates_t, sd.SetODE2Coordinates_t),
                                 (sd.GetODE2Coordinates_tt, sd.SetODE2Coordinates_tt)):
                    x = np.array(get(configuration=cfg))
                    u = x[trk_ltg]
                    for _ in range(model.shifts[k] - cache["shift_done"]):
                        u = trk.shift(u)
                    x[trk_ltg] = u
                    put(x, configuration=cfg)
            cache["shift_done"] = int(model.shifts[k])
        load_step(k)
        return True

    bar_holder = {}

    def record(k):
        x = np.asarray(sd.GetODE2Coordinates())
        out_q[k] = x[veh_ltg]
        out_v[k] = np.asarray(sd.GetODE2Coordinates_t())[veh_ltg]
        out_a[k] = np.asarray(sd.GetODE2Coordinates_tt())[veh_ltg]
        if w_loc.size:
            qi = np.zeros(n_int)
            if trk is not None:
                qi[:trk.n] = x[trk_ltg]
            for i, kk in pos.items():
                qi[kk] = x[veh_ltg[i]]
            out_P[k] = hertz_forces(compressions(qi), G)
            if NM:
                out_zr[k] = cache["Z"] @ qi[:NM]

    def post_step(mbs_, t):
        k = step_of(t)
        record(k)
        if k % 500 == 0:
            bar_holder["bar"].update(500)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    mbs.SetPostStepUserFunction(post_step)
    settings = _settings(exu, sc)
    with _quiet(exu), progress_bar(n, "exudyn", progress) as bar:
        bar_holder["bar"] = bar
        record(0)
        out_a[0] = np.nan  # filled below from the initial accelerations Exudyn computes
        try:
            mbs.SolveDynamic(settings)
        except (exu.SolverError, RuntimeError, ValueError) as exc:
            reached = _time_reached(mbs, sc.dt)
            raise SolverError(f"Exudyn solver failed: {exc}", reached) from None
    out_a[0] = _initial_accelerations(model)
    return out_q, out_v, out_a, out_P, out_zr


def _initial_accelerations(model: CoupledModel) -> np.ndarray:
    """Vehicle accelerations at t = 0 from the equations of motion (the state starts at rest)."""
    veh = model.vehicle
    f = model.vehicle_force(0.0) - veh.wheel.T @ model.P_init - veh.K @ model.q0
    return np.linalg.solve(veh.M, f)


def _time_reached(mbs, dt: float) -> float:
    try:
        return max(0.0, float(mbs.sys["dynamicSolver"].it.currentTime) - dt)
    except Exception:  # the solver object may not exist if it failed during set-up
        return 0.0
