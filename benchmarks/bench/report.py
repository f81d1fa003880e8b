"""The bench's Markdown report: one table row per measure, with its target and verdict."""

from __future__ import annotations

from typing import Any

from benchmarks.bench.measure import ratio


def _f(x: Any, fmt: str = "{:,.0f}") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "PASS" if x else "FAIL"
    return fmt.format(x)


def _pf(x: bool | None) -> str:
    return "n/a" if x is None else ("**PASS**" if x else "**FAIL**")


def table_rows(res: dict[str, Any]) -> list[dict[str, str]]:
    s = res["sections"]
    rows: list[dict[str, str]] = []

    def row(name, rgsc, sb3, rat, target, passed):
        rows.append({"measure": name, "rgsc": rgsc, "sb3": sb3, "ratio": rat,
                     "target": target, "result": passed})  # fmt: skip

    if "train" in s:
        t = s["train"]
        sb = t["sb3"].get("median")
        row("Training, 1 process, 1 thread (env steps/s)", _f(t["rgsc"]["median"]),
            _f(sb) if sb else "skipped", _f(t["ratio_rgsc_sb3"], "{:.2f}×"),
            f"≥ {t['target']}×", _pf(t["pass"]))  # fmt: skip
        sbf = t["sb3_flush_denormal"].get("median")
        row("  same, SB3 with torch.set_flush_denormal(True) (info)", _f(t["rgsc"]["median"]),
            _f(sbf) if sbf else "skipped", _f(t["ratio_rgsc_sb3_flush_denormal"], "{:.2f}×"),
            "—", "info")  # fmt: skip
    if "sweep" in s:
        w = s["sweep"]
        row("Sweep, local executor, 2 workers (agent-updates/s, gross)",
            _f(w["gross_updates_per_s"]["median"]), "—", "—", f"≥ {w['target']:.0f}",
            _pf(w["pass"]))  # fmt: skip
        row("  ceiling at the same moments: the update alone, 2 processes (agent-updates/s)",
            _f(w["ceiling_update_only_per_s"]["median"]), "—",
            _f(w["share_of_update_only"], "sweep {:.0%} of it"), "—", "info")  # fmt: skip
        row(f"  fp32 floor: the update's matmuls alone ({w['matmul_mflop_per_update']:.0f} "
            "MFLOP), 2 processes (agent-updates/s)",
            _f(w["floor_matmul_only_per_s"]["median"]), "—",
            _f(w["share_of_matmul_floor"], "sweep {:.0%} of it"), "—", "info")  # fmt: skip
        row(
            "  per-worker training rate inside runs (updates/s)",
            _f(w["per_worker_train_updates_per_s"]["median"]),
            "—",
            "—",
            "—",
            "info",
        )
        row(
            "  pool start-up (s) / non-run overhead per sweep (s)",
            f"{_f(w['pool_startup_s']['median'], '{:.1f}')} / "
            f"{_f(w['non_run_overhead_s']['median'], '{:.1f}')}",
            "—",
            "—",
            "—",
            "info",
        )
    if "success" in s:
        u = s["success"]
        for key, name, fmt in (("env_steps", "env steps", "{:,.0f}"),
                               ("train_wall_s", "wall s, training only", "{:,.1f}"),
                               ("total_wall_s", "wall s, with checks", "{:,.1f}")):  # fmt: skip
            a = u["rgsc"][key]["median"]
            if "skipped" in u["sb3"]:
                b_txt = "skipped"
                rat = None
            else:
                b = u["sb3"][key]["median"]
                b_txt = _f(b, fmt) if b is not None else "not reached"
                rat = ratio(a, b)
            row(f"Time to success, mass 1 ({name}; lower is better)",
                _f(a, fmt) if a is not None else "not reached", b_txt,
                _f(rat, "{:.2f}×"), "—", "info")  # fmt: skip
        sb_ok = "" if "skipped" in u["sb3"] else f", SB3 {u['sb3']['successes']}"
        row("  runs that succeeded within the cap", f"{u['rgsc']['successes']}{sb_ok}",
            "—", "—", f"cap {u['params']['cap']:,} steps", "info")  # fmt: skip
    if "eval" in s:
        e = s["eval"]
        row("Evaluation, Table 1 protocol: batched vs one at a time (episode-steps/s)",
            f"{_f(e['batched']['median'])} vs {_f(e['one_at_a_time']['median'])}", "—",
            _f(e["speedup"]["median"], "{:.1f}×"), f"≥ {e['target']:.0f}×",
            _pf(e["pass"]))  # fmt: skip
    if "curriculum" in s:
        c = s["curriculum"]
        row("Curriculum overhead: RGSC vs fixed, same budget (total_s)",
            _f(c["overhead"]["median"], "{:+.1%}"), "—", "—",
            f"≤ {c['target']:.0%}", _pf(c["pass"]))  # fmt: skip
        row(
            "  in-run share: curriculum_eval_s / training",
            _f(c["in_run_share"]["median"], "{:.1%}"),
            "—",
            "—",
            "—",
            "info",
        )
    if "quick" in s:
        q = s["quick"]
        label = "ESTIMATE"
        if q.get("kind") == "measured":
            # The file is `make bench-quick`'s, from whichever machine last ran it.
            cpu = (q.get("data") or {}).get("cpu")
            label = f"measured by `make bench-quick` on {cpu}" if cpu else "measured"
        w = q.get("wall_s")
        row(f"Quick profile wall clock ({label})",
            "—" if w is None else f"{w / 60:.0f} min", "—", "—", "—", "info")  # fmt: skip
    return rows


def to_markdown(res: dict[str, Any]) -> str:
    m = res["meta"]
    lines = [
        f"# rgsc benchmark (`--size {res['size']}`, {res['repeats']} repeats)",
        "",
        f"* date: {m['date']}; bench wall clock {res['wall_s'] / 60:.1f} min",
        f"* CPU: {m['cpu_model']}, {m['cores']} cores; flags of note: "
        f"{', '.join(m['cpu_flags_of_note']) or '—'}",
        f"* load average (1, 5, 15 min): start {res['load_start']}, end {res['load_end']} "
        "(it counts the bench's own processes: 1 in `train` and `eval`, 2 in `sweep`, "
        "`success` and `curriculum`; per section in the JSON)",
        f"* torch {m['torch']}, stable-baselines3 {m['stable_baselines3'] or 'not installed'}, "
        f"numpy {m['numpy']}, gymnasium {m['gymnasium']}, Python {m['python']}",
        "* network (400, 300), batch 64, one update per env step, pendulum mass 1; "
        "each process one torch thread; medians over repeats",
        f"* rgsc's DDPG update: {m.get('rgsc_update', 'not recorded')}",
        "",
        "| measure | rgsc | SB3 | ratio rgsc/SB3 | target | result |",
        "|---|---:|---:|---:|---|---|",
    ]
    for r in table_rows(res):
        lines.append(
            f"| {r['measure']} | {r['rgsc']} | {r['sb3']} | {r['ratio']} | {r['target']} "
            f"| {r['result']} |"
        )
    lines += ["", "Targets: " + ", ".join(f"{k} {_pf(v)}" for k, v in res["targets"].items())]
    q = res["sections"].get("quick", {})
    if q.get("kind") == "estimate" and q.get("wall_s") is not None:
        lines += ["", f"Quick profile: {q['note']}; {q['runs']} runs, "
                      f"≤ {q['train_env_steps_upper_bound']:,} training env steps."]  # fmt: skip
    lines += ["", "Per-section loads and raw values: the JSON file next to this one.", ""]
    return "\n".join(lines)
