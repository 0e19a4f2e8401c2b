"""stable-baselines3 for the RL studies (a helper module of the studies, not a study).

``sb3()`` imports stable-baselines3 (the ``rl`` extra) and puts torch on one thread. The policies
are small MLPs, and torch's intra-op threads spin while they wait: on 2 cores shared with the
environment's simulations and other jobs, PPO's updates took 17-20 times longer on torch's
default 2 threads than on one (2 048 steps of a cheap env, interleaved runs at load average 4).
"""
from __future__ import annotations

INSTALL = ("this needs stable-baselines3, the rl extra: pip install '.[rl]' (on a machine "
           "without a GPU install PyTorch's CPU build first, see the README)")


def sb3():
    """The stable_baselines3 module, torch on one thread; SystemExit with the install hint if
    it is not installed."""
    try:
        import stable_baselines3
        import torch
    except ImportError:
        raise SystemExit(INSTALL) from None
    torch.set_num_threads(1)
    return stable_baselines3
