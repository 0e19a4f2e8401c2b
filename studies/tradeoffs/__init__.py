"""The motor suspension as a whole design question, per mount technology: motor, frame, hanger
fatigue, track forces, robustness.

    python -m studies.tradeoffs --out docs/tradeoffs [--quick] [--workers 2]

Three design spaces (mbs.physics.mounts; the environment's ``mount=``), each over its own box,
log scale: ``viscous`` (Km1, Km2, Cm1, Cm2: the paper's hangers), ``elastomer`` (Km1, Km2 and
the loss factors eta1, eta2 in 0.05-0.3; Cm = eta K / omega_ref at the motor's pitch
frequency on its mounts) and ``hydraulic`` (the elastomer plus dampers Ch1, Ch2 that cost
DAMPER_COST of the motor objective per kN s/m). At 200, 250, 300 and 350 km/h (the default
German spectrum of each speed, ballasted track), on the spectral engine:

1. The constrained optimum per design space and speed (CMA-ES, ``cma``): minimise the motor
   objective (s1 + s2 + s3) / 3 subject to CONSTRAINTS (envs.objective: the frame and the hanger
   DELs no worse than Table 1 by the stated ratios, the static sag and the dynamic mount travel
   within stated limits), with the environment's penalty. Gains are stated against Table 1
   and against the rubber-damped Table 1 (its stiffness, eta = 0.1), side by side.
2. Viscous only, as context: the Pareto front (pymoo NSGA-II) of motor, frame, hanger DEL and
   wheel force; the motor-only optimum; the Km1 x Km2 landscape; Den Hartog's tuning; one-at-a-
   time sensitivities about Table 1 (the paper's Fig. 7 / Section 5 check).
3. Robust design: a scenario set of the four speeds x four spectra (German low and high,
   cn-hsr, FRA class 6) x a Latin hypercube (scipy.stats.qmc) of +-20 % on Mm, Jm, Kmb, L1, L2,
   Kpz, Cpz; each scenario normalised by Table 1 in that scenario. The robust optimum per
   design space minimises the mean + 2 std of (objective + penalty + cost) over the set (a
   multistart CMA-ES: the space's nominal optima, the other spaces' robust optima mapped into it,
   for the hydraulic mount also with the damping in the damper and the elastomer robust optimum
   with small dampers; a search from each of the best starts, the best point kept); the
   nominal optima are evaluated over the same set (how much they lose off-nominal), and both
   over a second, independent hypercube (out-of-sample check).
4. Verification in the time domain (Newmark and Exudyn, several seeds) of the baselines, each
   space's recommended and robust designs, with the shock cases (mbs.shock: 40 mm wheel flat,
   dipped joint).

5. The elastomer as hysteretic (complex stiffness, exact on the spectral engine frequency by
   frequency) against its equivalent viscous damping, the engines' common definition.

``python -m studies.tradeoffs.rubber`` (module ``rubber``) reruns study 1's elastomer and hydraulic
searches with the hangers hysteretic (Scenario ``mount_model="hysteretic"``), beside the viscous
stand-in, each optimum evaluated under both models.

Writes results.json, recommended.md, pareto.png, landscape.png, sensitivity.png, robust.png,
hysteretic.png in --out. ``--quick`` is a smoke run (small populations and hypercubes, one seed, Newmark only):
every file it writes says so.

The package: ``common`` (the design rules, spaces, evaluator, CMA-ES, one design's record),
``schema`` (the typed results.json), one module per study (``nominal``, ``viscous``, ``robust``,
``time_domain``, ``hysteretic``, each with its plots), ``markdown`` (recommended.md) and ``cli``
(the command line, ``python -m studies.tradeoffs``).
"""
