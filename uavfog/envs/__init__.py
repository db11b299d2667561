"""Gymnasium environments of the uavfog problem, with the certified optimum in ``info``
(docs/envs.md): ``uavfog/Stop-v0`` (where to serve the batch), ``uavfog/Assign-v0`` (the
sites of one batch), ``uavfog/Horizon-v0`` (where to be while a stream of batches comes)
and ``uavfog/Fleet-v0`` (where each UAV of a fleet serves it; its PettingZoo form, one
agent per UAV, is ``uavfog.envs.fleet_v0``).

Importing this package registers the four ids. Gymnasium 1.x no longer loads third-party
plug-ins by entry point, so make them either way::

    gymnasium.make("uavfog.envs:uavfog/Stop-v0")   # gymnasium imports uavfog.envs first
    import uavfog.envs; gymnasium.make("uavfog/Stop-v0")

Vector environments with worker processes (stable-baselines3's ``SubprocVecEnv``,
``AsyncVectorEnv``) need the first form: a worker does not run an ``import uavfog.envs``
that sits under ``if __name__ == "__main__":`` or in a notebook, and Gymnasium then raises
``NamespaceNotFound`` for the plain id. A new environment adds one line to ``ENV_IDS`` and
subclasses ``uavfog.envs.rules.UavfogEnv`` (its rules: docs/envs.md).
"""

from __future__ import annotations

import gymnasium

ENV_IDS = {
    "uavfog/Stop-v0": "uavfog.envs.stop:StopEnv",
    "uavfog/Assign-v0": "uavfog.envs.assign:AssignEnv",
    "uavfog/Horizon-v0": "uavfog.envs.horizon:HorizonEnv",
    "uavfog/Fleet-v0": "uavfog.envs.fleet:FleetEnv",
}


def register_envs() -> None:
    """Register the ids of ``ENV_IDS`` that are not registered yet (idempotent)."""
    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


register_envs()
