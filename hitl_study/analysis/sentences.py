"""APA result sentences for results.md and the report, from the results dictionary."""

from __future__ import annotations

from hitl_study.analysis import apa
from hitl_study.analysis.apa import short
from hitl_study.analysis import names as N
from hitl_study.analysis.spec import AnalysisSpec

EFFECT_LABELS = {"method": "method", "task": "task", "method:task": "method × task"}


def _row(spec: AnalysisSpec, row: str) -> str:
    return N.OVERALL.lower() if row == N.OVERALL else spec.task_label(row)


def anova_sentences(results: dict, spec: AnalysisSpec) -> list[tuple[str, list[str]]]:
    """Per metric: a heading and its sentences (omnibus effects, then post-hoc comparisons)."""
    sections = []
    focal = spec.method_label(spec.focal)
    for name, anova in results["anova"].items():
        metric = spec.metric(name)
        lines = []
        if anova.get("error"):
            lines.append(f"No ANOVA: {anova['error']}.")
        for effect in anova["effects"]:
            lines.append(f"Main effect of {EFFECT_LABELS.get(effect[N.EFFECT], effect[N.EFFECT])}"
                         if ":" not in effect[N.EFFECT] else
                         f"Interaction {EFFECT_LABELS.get(effect[N.EFFECT], effect[N.EFFECT])}")
            lines[-1] += f": {apa.anova_effect(effect)} (n = {anova['n']})."
        for entry in results["posthoc"][name]:
            means = ("" if entry["mean_focal"] is None else
                     f"M = {apa.number(entry['mean_focal'])} vs "
                     f"{apa.number(entry['mean_baseline'])}, ")
            lines.append(
                f"{focal} vs {spec.method_label(entry['baseline'])}, {_row(spec, entry['row'])}: "
                f"{means}{apa.paired_t(entry)} ({entry['correction']}, n = {entry['n']}).")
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
            lines.append(f"  {focal} vs {spec.method_label(w['baseline'])}: Mdn = "
                         f"{apa.number(w['median_focal'], 1)} vs {apa.number(w['median_baseline'], 1)}, "
                         f"{text} ({w['p_correction']}).")
    return lines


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
    for heading, lines in anova_sentences(results, spec):
        out += [f"## {heading}", "", "Repeated-measures ANOVA, method × task (method alone with "
                "one task), on per-participant cell means (Greenhouse-Geisser corrected where a "
                "factor has more than two levels); paired t post-hoc tests.", ""]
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
