"""RGSC for any agent and any Gymnasium environment.

* :mod:`rgsc.integrations.gymnasium` — :class:`~rgsc.integrations.gymnasium.CurriculumWrapper`,
  which applies a curriculum's setting to any env at every reset (``set_physics`` or a
  setter of your own), and the seeded evaluation of a policy on one setting;
* :mod:`rgsc.integrations.schedule` — :class:`~rgsc.integrations.schedule.CurriculumSchedule`,
  Algorithm 1 around any learner that trains on the wrapper (no learning library needed);
* :mod:`rgsc.integrations.sb3` — :class:`~rgsc.integrations.sb3.RGSCCallback`, the schedule
  as a Stable-Baselines3 callback (needs ``pip install rgsc[sb3]``);
* :mod:`rgsc.integrations.sb3_ddpg` — Stable-Baselines3's DDPG set up as rgsc's, the learner
  check's peer learner.

SB3's SAC and PPO under RGSC against joint sampling (the notebook ``10_sb3_integration``) is
an experiment built on these: :mod:`rgsc.experiments.sb3_study` trains it and
:mod:`rgsc.reporting.sb3_study` reports it.

Nothing here imports Stable-Baselines3 until :mod:`rgsc.integrations.sb3` is imported.
"""
