"""Side-by-side benchmark of rgsc against Stable-Baselines3: ``make bench``.

    python -m benchmarks.bench --size full --repeats 3   # the real bench (make bench)
    python -m benchmarks.bench --size tiny --repeats 1   # seconds: what tests/test_bench.py runs

Modules: :mod:`~benchmarks.bench.config` (network, sizes, targets),
:mod:`~benchmarks.bench.subjects` (the two DDPGs), :mod:`~benchmarks.bench.tasks` (one
measurement each, in its own process), :mod:`~benchmarks.bench.measure` (running a task,
medians), :mod:`~benchmarks.bench.sections`, :mod:`~benchmarks.bench.report` (the Markdown)
and :mod:`~benchmarks.bench.run` (the command line). The machine comes from
:mod:`rgsc.machine`, the protocol's constants from :mod:`rgsc.evaluation`.

Everything runs in one invocation on one machine, with the paper's network (400, 300), batch
64, one update per env step and the gym pendulum at mass 1. Sections (``--sections``):

``train``       single-process training throughput (env steps/s with updates), rgsc's DDPG
                against SB3's DDPG, each in a fresh process with one torch thread, repeats
                interleaved (rgsc, SB3, rgsc, SB3, ...). SB3 is also run with
                ``torch.set_flush_denormal(True)`` (rgsc's DDPG sets it) as an extra row,
                so the table shows how much of the gap that one setting explains.
``sweep``       agent-updates/s of ``run_sweep(..., workers=2)`` (the local executor) over a
                few identical fixed-pendulum specs (``full``: 4 runs of 20 episodes, two per
                worker): gross (wall clock of the whole sweep, from a fresh pool, nothing
                subtracted), and separately the pool's start-up and the per-run
                times from each run's ``timings.json``. Before each repeat, two
                ceilings at that moment, both cores busy: rgsc's update alone (no env, no
                evaluation) and the update's own fp32 matmuls alone (captured from one
                update and replayed), so a miss can be read as the code's or the host's:
                this VM's speed drifts by up to 1.7× within an hour.
``success``     time to the paper's success criterion on test mass 1 (6 fixed test episodes,
                mean over episodes of the max |deviation| over the last 100 of 300 steps
                < 15°), checked at the first episode end at or after every ``check_every``
                env steps, up to a cap; env steps and wall clock (training only, checks
                excluded; and with checks). Runs go two at a time on the two cores (longest
                first), so these wall clocks are measured with two benchmark processes busy.
``eval``        the Table 1 protocol (10 test masses × 6 episodes × 300 steps) for one
                policy: batched (``pendulum_success``) against one episode at a time (a
                plain loop over ``gym.make`` envs, one actor forward per step). Per repeat
                the one-at-a-time protocol is timed once (1.3–3 s) and the batched one over
                15 whole protocols back to back, per protocol (one is ~0.1 s: too short to
                time alone on this host).
``curriculum``  RGSC over masses [2, 4, 6, 8, 10] against a fixed setting (mass 6) with the
                same training budget, both through ``rgsc.experiments.runner.execute``
                (``run_sweep``), the two of a pair at once, one per core, so that both see
                the same machine load (run one after the other, the ratio mostly measured
                the load's drift); overhead = median over pairs of the ``total_s`` ratio
                − 1, and the in-run share ``curriculum_eval_s / (train_s −
                curriculum_eval_s)``.
``quick``       the wall clock of the ``quick`` profile: read from
                ``benchmarks/results/quick_profile_wallclock.json`` when that file exists,
                otherwise an *estimate* from the per-run costs measured above (see
                :func:`section_quick`); never run here.

Each number is a median over ``--repeats`` (≥ 3 for the targets). ``--size tiny`` is a smoke
test of the script (seconds): short episodes, tiny budgets, measurements in the bench's own
process and one at a time; its numbers are not the benchmark's. Results go to
``<out>/bench_<size>.json`` and ``<out>/bench_<size>.md`` with the machine's CPU model,
core count, load averages, library versions and the date. Without SB3 installed (or with
``--no-sb3`` / ``RGSC_BENCH_NO_SB3=1``) the SB3 parts are marked skipped and the rest runs.
"""

from benchmarks.bench.tasks import capture_matmuls

__all__ = ["capture_matmuls"]
