"""The Newmark stepper (mbs.engines.newmark_stepper) and MotorSuspensionControl-v0: the stepper
against simulate(), the semi-active damper's passivity and range, the lag's first-order step
response, Gymnasium's env checker, the reward's normalisation."""
import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the envs)
from mbs import Parameters, Scenario, simulate
from mbs.engines.newmark_stepper import NewmarkStepper

SIGNALS = ("motor1_z_acc", "motor1_pitch_acc", "motor3_z_acc", "frame1_z_acc", "wheel1_force",
           "carbody_z_acc", "motor1_clearance")


def nrms(x, ref):
    return np.sqrt(np.mean((x - ref) ** 2)) / np.sqrt(np.mean((ref - ref.mean()) ** 2))


def run_constant(sc, c, chunk=4):
    st = NewmarkStepper(sc)
    while st.steps_left:
        st.advance(min(chunk, st.steps_left), c)
    return st


def test_constant_passive_damping_reproduces_simulate():
    sc = Scenario(duration=0.3, seed=5)
    st = run_constant(sc, np.array([sc.params.Cm1, sc.params.Cm2] * 4))
    ref, res = simulate(sc, engine="newmark", progress=False), st.result()
    for key in SIGNALS:
        assert nrms(res.signal(key), ref.signal(key)) <= 1e-8, key


def test_rebuilt_damping_matches_simulate_with_those_dampers():
    """A coefficient other than the scenario's rebuilds the vehicle's iteration arrays; the
    run equals simulate() of a scenario with that Cm1 = Cm2 to rounding. The accelerations are
    a0 (x - q) with a0 = 1.6e7 s^-2 and q ~ 0.6 m of static sag: a rounding of q moves them
    by ~1e-9 m/s2, which is 1e-8 to 1e-7 of the car body's small acceleration and of the
    stator-rotor clearance; the motors', frames' and wheels' signals stay far below 1e-8."""
    c = 2e3
    sc = Scenario(duration=0.3, seed=5)
    st = run_constant(sc, np.full(8, c))
    ref = simulate(sc.replace(params=Parameters().replace(Cm1=c, Cm2=c)), engine="newmark",
                   progress=False)
    res = st.result()
    for key in SIGNALS:
        tol = 1e-7 if key in ("carbody_z_acc", "motor1_clearance") else 1e-8
        assert nrms(res.signal(key), ref.signal(key)) <= tol, key



def test_rebuilt_iteration_arrays_equal_a_fresh_inverse():
    """The rebuild updates the scenario's Kv_eff^-1 for the 8 hangers' change (Woodbury);
    its arrays equal a fresh numpy inverse's to rounding (1e-12 relative to each array's
    largest entry: the update's 8 x 8 system has a condition of ~1.1 over the env's range),
    for coefficients over the env's range and far outside it (0 and 1e7 N s/m)."""
    from envs.motor_suspension_control import C_MAX, C_MIN
    from mbs.engines.newmark_stepper import _rebuild, _woodbury_inverse
    st = NewmarkStepper(Scenario(duration=0.01, seed=5))
    W = st.model.vehicle.wheel
    rng = np.random.default_rng(0)
    cases = ([rng.uniform(C_MIN, C_MAX, 8) for _ in range(20)]
             + [rng.choice([0.0, C_MIN, C_MAX, 1e7], 8) for _ in range(10)])
    for c in cases:
        dc = c - st.c_passive
        _rebuild(st.KaM, st.C0, st.Wh, dc, st.a1, st.M, st.fg, st.fu, st.wheel, st._ref,
                 st._Av, st._Bv, st._gv, st._uv, st._Gv, st._Hv, st._Kinv, st._C, st._wb)
        C = st.C0 + st.Wh.T @ np.diag(dc) @ st.Wh
        Ki = np.linalg.inv(st.KaM + st.a1 * C)
        for got, ref in ((st._C, C), (st._Kinv, Ki), (st._Av, Ki @ st.M), (st._Bv, Ki @ C),
                         (st._gv, Ki @ st.fg), (st._uv, Ki @ st.fu), (st._Gv, Ki @ W.T),
                         (st._Hv, W @ Ki @ W.T)):
            assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()
    # an update whose 8 x 8 system is singular (here I + D P = diag(0, 1, ..., 1)) is refused,
    # for the rebuild to refactorise instead, not divided by zero
    d = np.zeros(8)
    d[0] = -1.0
    assert not _woodbury_inverse(np.eye(18), np.eye(18)[:, :8].copy(), np.eye(8), d,
                                 np.empty((18, 18)), np.empty((34, 8)))


def test_a_rebuild_that_cannot_factorise_stops_the_run_at_its_time():
    """Where neither the Woodbury update nor a Cholesky refactorisation works, advance() raises
    a SolverError naming the time reached instead of marching on undefined iteration arrays
    (the kernels run without numba's runtime, so the rebuild has no LAPACK fallback). Both are
    broken on purpose: P = -(a1 dc)^-1 I makes I + D P zero, and a negative K_eff is not
    positive definite."""
    from mbs.util.errors import SolverError
    st = NewmarkStepper(Scenario(duration=0.05, seed=5))
    st.advance(8, st.c_passive)
    dc = 100.0
    st._ref[8][:] = -np.eye(8) / (st.a1 * dc)      # in place: the kernel's arguments hold them
    st.KaM[:] = -np.eye(st.KaM.shape[0])
    with pytest.raises(SolverError) as err:
        st.advance(4, st.c_passive + dc)
    assert err.value.time_reached == pytest.approx(8 * st.dt)
    assert st.n == 8


_COUNT_ALLOCATIONS = """
import numpy as np
from numba.core.runtime import rtsys
from mbs import Scenario
from mbs.engines.newmark_batch import NewmarkBatch
from mbs.engines.newmark_stepper import NewmarkStepper
rng = np.random.default_rng(0)
st = NewmarkStepper(Scenario(duration=0.5, seed=1))
b = NewmarkBatch(st, 3)
st.advance(40, st.c_passive)
for i in range(3):
    b.load(i, st)
b.advance(4, rng.uniform(500, 8000, (3, 8)), 0.01)        # every kernel compiled or loaded
before = rtsys.get_allocation_stats().alloc
for k in range(50):        # 200 steps: window shifts, contact solves, rebuilds with the lag
    st.advance(4, rng.uniform(500, 8000, 8), 0.01)
    b.advance(4, rng.uniform(500, 8000, (3, 8)), 0.01, lag_update="step")
print(rtsys.get_allocation_stats().alloc - before)
"""


def test_the_step_kernels_allocate_nothing():
    """The stepper's and the batch's kernels, and everything they call, allocate nothing
    while they march (numba's allocation count, NUMBA_NRT_STATS): their step kernels run
    without numba's runtime (STEP_KERNEL), which refuses to compile an allocation in their own
    code, but a function they call that was compiled earlier for another caller is linked as
    it is, so only this count sees an allocation there. Before the scratch arrays came from the
    callers, these 200 steps allocated 6661 times."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    r = subprocess.run([sys.executable, "-c", _COUNT_ALLOCATIONS], capture_output=True,
                       text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.split()[-1]) == 0

def short_env(**kw):
    kw = {"settle_s": 0.1, "episode_s": 0.1, **kw}
    return gym.make("MotorSuspensionControl-v0", **kw)


@pytest.mark.parametrize("c_min", [50.0, None])
def test_semi_active_damper_never_injects_energy_and_stays_in_range(c_min):
    """c_min = 50 N s/m lies below the passive design's 100: the coefficient is in range from
    the first step. The default c_min (1.77e3) lies above it: the episode starts from the
    passive design's coefficients and the lag carries them into the range, never out."""
    env = short_env() if c_min is None else short_env(c_min=c_min)
    u = env.unwrapped
    env.reset(seed=2)
    env.action_space.seed(0)
    done = False
    while not done:
        *_, done, _ = env.step(env.action_space.sample())
    st = u.stepper
    k0 = u.settle_steps + 1
    c = st.damping_history()[k0:]                 # applied over each step of the episode
    sdot = st.histories()[1][k0:] @ st.Wh.T       # each damper's stroke velocity, m/s
    force = c * sdot                              # the damper's tension, N
    power = -force * sdot                         # what it gives the vehicle, W
    assert np.all(power <= 0.0)
    assert np.all(c <= u.c_max)
    below = c < u.c_min
    if c_min is not None:
        assert not below.any()
    else:       # below c_min only while rising from the passive value, within a few lags
        assert np.all(np.diff(c, axis=0)[below[1:]] >= 0)
        assert not below[int(5 * u.lag_s / 5e-4):].any()
    assert np.ptp(c) > 0.5 * (u.c_max - u.c_min)  # the random actions did move it


@pytest.mark.parametrize("update", ["step", "chunk"])
def test_lag_step_response_is_first_order(update):
    tau, dt = 0.01, 5e-4
    st = NewmarkStepper(Scenario(duration=0.06, seed=1))
    c0, c1 = st.c_passive[0], 1.5e4
    chunk = 4
    while st.steps_left:
        st.advance(chunk, np.full(8, c1), lag_s=tau, lag_update=update)
    c = st.damping_history()[1:, 0]
    r = (c - c0) / (c1 - c0)
    hold = 1 if update == "step" else chunk
    k = np.arange(len(r)) // hold                 # the block each step lies in
    t0, t1 = k * hold * dt, (k + 1) * hold * dt
    # the mean of 1 - exp(-t / tau) over each block
    expected = 1.0 - tau / (t1 - t0) * (np.exp(-t0 / tau) - np.exp(-t1 / tau))
    assert np.max(np.abs(r - expected)) < 1e-12
    # and the lag state itself at the end is 1 - exp(-t / tau)
    t_end = st.n * dt
    assert abs((st.c_state[0] - c0) / (c1 - c0) - (1 - np.exp(-t_end / tau))) < 1e-12


def test_no_lag_applies_the_command_at_once():
    st = NewmarkStepper(Scenario(duration=0.01, seed=1))
    st.advance(4, np.full(8, 7e3), lag_s=0.0)
    assert np.all(st.damping_history()[1:5] == 7e3)


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env
    for actuator in ("semi-active", "active"):
        env = short_env(actuator=actuator, episode_s=0.02)
        check_env(env.unwrapped, skip_render_check=True)


def test_passive_table1_scores_minus_one_and_is_the_simulate_run():
    """With c_min at Table 1's Cm the action -1 is the passive design: on its normalisation
    episode it scores -1 per step on average, and the episode is simulate() of env.scenario."""
    p = Parameters()
    env = short_env(c_min=p.Cm1, speed_kmh=300)
    u = env.unwrapped
    env.reset(seed=4)
    assert u.scenario.seed == 4 and u.scenario.speed_kmh == 300
    rewards, done = [], False
    while not done:
        _, r, _, done, info = env.step(-np.ones(8, dtype=np.float32))
        rewards.append(r)
        assert not info["contact_loss"]
    assert len(rewards) == u.n_control
    assert abs(np.mean(rewards) + 1.0) < 1e-9
    ref = simulate(u.scenario, engine="newmark", progress=False)
    res = u.episode_result()
    for key in SIGNALS:
        assert nrms(res.signal(key), ref.signal(key)) <= 1e-8, key


def test_action_maps_and_options():
    env = short_env()
    u = env.unwrapped
    a = np.linspace(-1, 1, 8)
    assert np.allclose(u.action_of(u.damping_of(a)), a)
    assert u.damping_of(-1.0) == pytest.approx(u.c_min) and u.damping_of(1.0) == pytest.approx(u.c_max)
    env.reset(seed=1, options={"speed_kmh": 200, "irregularity": "german-high"})
    assert u.scenario.speed_kmh == 200 and u.scenario.spectrum == "german-high"
    _, _, _, _, info = env.step(np.full(8, 3.0, dtype=np.float32))
    assert info["clipped"]
    with pytest.raises(ValueError):
        env.step(np.full(8, np.nan, dtype=np.float32))


def test_controllers_velocity_estimate_and_actions():
    """The controllers' integrated hanger-point velocities follow the model's (geometry and
    signs of envs.controllers.hanger_offsets), and their actions stay in the box."""
    from envs.controllers import Groundhook, Hybrid, Skyhook, hanger_offsets
    env = short_env(lag_s=0.0, settle_s=0.2, episode_s=0.3)
    u = env.unwrapped
    x = hanger_offsets(u.params)
    for ctl in (Skyhook("on-off"), Skyhook("continuous"), Groundhook(), Hybrid(0.5)):
        obs, _ = env.reset(seed=11)
        ctl.reset(u)
        est, true, done = [], [], False
        while not done:
            a = ctl(obs)
            assert a.shape == (8,) and np.all(np.abs(a) <= 1.0)
            st = u.stepper
            names, v = st.model.vehicle.names, st.vv
            est.append(ctl.v_m.copy())
            true.append([v[names.index(f"zm{i}")] - x[2 * (i - 1) + j] * v[names.index(f"bm{i}")]
                         for i in range(1, 5) for j in range(2)])
            obs, _, _, done, _ = env.step(a)
        est, true = np.array(est)[50:], np.array(true)[50:]     # after the leak's start-up
        for h in range(8):
            assert np.corrcoef(est[:, h], true[:, h])[0, 1] > 0.95


def test_an_episode_result_keeps_its_run_after_the_next_reset():
    """episode_result() holds copies: the next episode on the same realisation, which the env's
    stepper writes over the same history arrays, leaves an earlier Result as it was."""
    env = gym.make("MotorSuspensionControl-v0", episode_s=0.1, settle_s=0.05)
    env.reset(seed=1)
    for _ in range(5):
        env.step(env.action_space.sample())
    first = env.unwrapped.episode_result()
    P, x = first.P.copy(), first.x.copy()
    env.reset(seed=1)
    for _ in range(40):
        env.step(env.action_space.sample())
    assert np.array_equal(first.P, P) and np.array_equal(first.x, x)
