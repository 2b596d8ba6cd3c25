"""APA result sentences for results.md and the report, from the results dictionary."""

from __future__ import annotations

from hitl_study.analysis import apa
from hitl_study.analysis.apa import short
from hitl_study.analysis import names as N
from hitl_study.analysis.spec import AnalysisSpec

EFFECT_LABELS = {"method": "method", "task": "task", "method:task": "method × task"}


def _row(spec: AnalysisSpec, row: str) -> str:
    return N.OVERALL.lower() if row == N.OVERALL else spec.task_label(row)


def _effect_line(effect: dict, n: int) -> str:
    name = EFFECT_LABELS.get(effect[N.EFFECT], effect[N.EFFECT])
    head = f"Interaction {name}" if ":" in effect[N.EFFECT] else f"Main effect of {name}"
    return f"{head}: {apa.anova_effect(effect)} (n = {n})."


def _posthoc_line(entry: dict, focal: str, spec: AnalysisSpec) -> str:
    """One post-hoc comparison: paired t with Hedges g, or Wilcoxon with r, each with its CI."""
    where = f"{focal} vs {spec.method_label(entry['baseline'])}, {_row(spec, entry['row'])}"
    if entry["test"] == "wilcoxon":
        medians = ("" if entry["median_focal"] is None else
                   f"Mdn = {apa.number(entry['median_focal'])} vs "
                   f"{apa.number(entry['median_baseline'])}, ")
        ci = "" if entry.get("rbc_ci_low") is None else \
            f", r {apa.interval(entry['rbc_ci_low'], entry['rbc_ci_high'], entry['ci_level'])}"
        return (f"{where}: {medians}Wilcoxon {apa.wilcoxon(entry)}{ci} "
                f"({entry['p_correction']}, n = {entry['n']}).")
    means = ("" if entry["mean_focal"] is None else
             f"M = {apa.number(entry['mean_focal'])} vs {apa.number(entry['mean_baseline'])}, ")
    g = "" if entry.get("g") is None else (
        f", g = {apa.number(entry['g'])}, "
        f"{apa.interval(entry['g_ci_low'], entry['g_ci_high'], entry['ci_level'], False)}")
    return f"{where}: {means}{apa.paired_t(entry)}{g} ({entry['correction']}, n = {entry['n']})."


def assumption_line(checks: dict) -> str:
    """``Assumptions: Mauchly method W = .81, p = .351, ε = .84; ...; Shapiro-Wilk ...``."""
    from hitl_study.analysis.footnotes import normality_text, sphericity_text  # footnotes imports us

    spher = "; ".join(sphericity_text(e) for e in checks["sphericity"]) or "none (no ANOVA fitted)"
    return f"Assumptions of the RM ANOVA: Mauchly {spher}; {normality_text(checks['normality'])}."


def anova_sentences(results: dict, spec: AnalysisSpec) -> list[tuple[str, list[str]]]:
    """Per metric: a heading and its sentences (omnibus, post-hoc comparisons, assumptions)."""
    sections = []
    focal = spec.method_label(spec.focal)
    for name, posthoc in results["posthoc"].items():
        metric = spec.metric(name)
        lines = []
        anova = results["anova"].get(name)
        if anova is not None:
            if anova.get("error"):
                lines.append(f"No ANOVA: {anova['error']}.")
            if anova["test"] == "art_anova":
                lines.append("Aligned rank transform ANOVA (Wobbrock et al. 2011), F tests on "
                             "aligned ranks, uncorrected:")
            lines += [_effect_line(effect, anova["n"]) for effect in anova["effects"]]
        for f in results.get("rank_tests", {}).get(name, []):
            lines.append(f"Friedman across methods, {_row(spec, f['row'])}: {apa.friedman(f)} "
                         f"(n = {f['n']}).")
        lines += [_posthoc_line(entry, focal, spec) for entry in posthoc]
        if name in results.get("assumptions", {}):
            lines.append(assumption_line(results["assumptions"][name]))
        sections.append((metric.label, lines))
    return sections


def success_sentences(results: dict, spec: AnalysisSpec) -> list[str]:
    """Per task: Cochran's Q and exact McNemar comparisons; overall: tests on per-participant rates."""
    focal = spec.method_label(spec.focal)
    lines = []
    for c in results["cochran"]:
        lines.append(f"Cochran's Q, {_row(spec, c['row'])}: {apa.cochran(c)} ({c['n_blocks']} "
                     f"participant × trial blocks, n = {c['n']}).")
        lines += [f"  {focal} vs {spec.method_label(e['baseline'])}: {_rate(e['rate_focal'])} vs "
                  f"{_rate(e['rate_baseline'])}, {apa.mcnemar(e)} ({e['correction']})."
                  for e in results["mcnemar"] if e["row"] == c["row"]]
    overall = results.get("success_overall")
    if overall:
        f = overall["friedman"]
        lines.append(f"Overall, on per-participant success rates (each participant one block): "
                     f"Friedman {apa.friedman(f)} (n = {f['n']}).")
        lines += [f"  {focal} vs {spec.method_label(w['baseline'])}: Mdn = "
                  f"{_rate(w['median_focal'])} vs {_rate(w['median_baseline'])}, "
                  f"Wilcoxon {apa.wilcoxon(w)} ({w['p_correction']})."
                  for w in overall["wilcoxon"]]
    return lines


def _rate(value: float | None) -> str:
    return apa.MISSING if value is None else f"{apa.number(value, 1)} %"


def synthetic_banner(results: dict) -> str | None:
    """The warning shown atop every output when synthetic participants were analysed."""
    counts = results.get("synthetic") or {}
    if not counts.get("synthetic"):
        return None
    named = ", ".join(counts["participants"][:10]) + (", ..." if counts["synthetic"] > 10 else "")
    return (f"SYNTHETIC DATA: {counts['synthetic']} of {counts['total']} participants are "
            f"synthetic (simulated: {named}); {counts['real']} real. These results do not "
            "describe people (analysed with --include-synthetic).")


def likert_sentences(results: dict, spec: AnalysisSpec) -> list[str]:
    """Friedman per item x task, each followed by its Wilcoxon comparisons."""
    lines = []
    focal = spec.method_label(spec.focal)
    posthoc = results["wilcoxon"]
    for f in results["friedman"]:
        lines.append(f"{f['item']}, {_row(spec, f['row'])}: Friedman {apa.friedman(f)} (n = {f['n']}).")
        for w in (w for w in posthoc if w["item"] == f["item"] and w["row"] == f["row"]):
            text = apa.wilcoxon(w) if w["note"] is None else w["note"]
            ci = "" if w["note"] is not None or w.get("rbc_ci_low") is None else \
                f", r {apa.interval(w['rbc_ci_low'], w['rbc_ci_high'], w['ci_level'])}"
            lines.append(f"  {focal} vs {spec.method_label(w['baseline'])}: Mdn = "
                         f"{apa.number(w['median_focal'], 1)} vs {apa.number(w['median_baseline'], 1)}, "
                         f"{text}{ci} ({w['p_correction']}).")
    return lines


METHOD_WORDS = {
    "rm_anova": "Repeated-measures ANOVA, method × task (method alone with one task), on "
                "per-participant cell means (Greenhouse-Geisser corrected where a factor has more "
                "than two levels); paired t post-hoc tests with Hedges g.",
    "friedman": "Friedman tests across methods within each task and overall (a participant's "
                "mean over the tasks), on per-participant cell means; Wilcoxon signed-rank "
                "post-hoc tests in the same rows, with the rank-biserial r.",
    "art_anova": "Aligned rank transform ANOVA, method × task, on per-participant cell means "
                 "(Wobbrock et al. 2011); Wilcoxon signed-rank post-hoc tests per row.",
}


def _bullets(lines: list[str]) -> list[str]:
    return [f"- {line}" if not line.startswith("  ") else f"  - {line.strip()}" for line in lines]


def results_markdown(results: dict, spec: AnalysisSpec) -> str:
    """The text of results.md: data summary, skipped metrics, sentences per test, dropped participants."""
    w = spec.wilcoxon
    banner = synthetic_banner(results)
    out = [f"# {spec.title}: results", "", *([f"> **{banner}**", ""] if banner else []),
           f"{results['n_participants']} participants; methods: "
           f"{', '.join(spec.method_label(m) for m in results['methods'])}; tasks: "
           f"{', '.join(spec.task_label(t) for t in results['tasks'])}; α = {short(spec.alpha)}.", ""]
    for note in results[N.SKIPPED] + results["notes"]:
        out.append(f"- {note}")
    if results[N.SKIPPED] or results["notes"]:
        out.append("")
    for name, (heading, lines) in zip(results["posthoc"], anova_sentences(results, spec)):
        out += [f"## {heading}", "", METHOD_WORDS[results["tests"].get(name, "rm_anova")], ""]
        out += [f"- {line}" for line in lines] + [""]
    if results["cochran"] or results.get("success_overall"):
        out += ["## Success", ""] + _bullets(success_sentences(results, spec)) + [""]
    if results["friedman"]:
        out += ["## Likert items", "", f"Wilcoxon signed-rank: scipy method = {w.method}, "
                f"zero_method = {w.zero_method}, continuity correction = {w.correction}.", ""]
        out += _bullets(likert_sentences(results, spec)) + [""]
    out += ["## Excluded participants", ""]
    out += ([f"- {e['participant']}: {e['reason']}" for e in results.get(N.EXCLUDED, [])]
            or ["None: the spec excludes no one."]) + [""]
    out += ["## Dropped participants", ""]
    if results[N.DROPPED]:
        out += [f"- {d['participant']} ({d['test']}): {d['reason']}" for d in results[N.DROPPED]]
    else:
        out.append("None: every test used every participant.")
    return "\n".join(out) + "\n"
