# Analysis of the HITL-D user study, stage 1 (docs/study.md).
# `hitl-study analyze --data EXPORT --spec analysis/user_study.yaml --out OUT`
# Identical to the built-in default (hitl_study.analysis.spec.AnalysisSpec()); a test checks it.
title: HITL-D user study, stage 1
alpha: 0.05
focal: hitl_d                 # the method whose cells get the marks
methods:                      # data ids in column order, with display labels
  - {id: cartesian, label: Cartesian}
  - {id: point_and_go, label: Point-and-Go}
  - {id: hitl_d, label: HITL-D}
tasks:
  - {id: unstack, label: Unstack Cubes}
  - {id: screwdriver, label: Screwdriver}
  - {id: shape_match, label: Shape Match}
  - {id: all, label: All tasks}   # forms given once per method
baselines:                    # focal significantly better than ... -> mark
  - {method: point_and_go, mark: bold}
  - {method: cartesian, mark: underline}
correction: holm              # per family: the baselines compared after one omnibus test / table row
completion_time: all          # or successful: failed trials dropped first (listwise RM ANOVA)
metrics:                      # test: rm_anova (+ paired t) | friedman | art_anova (+ Wilcoxon)
  - name: completion_time
    label: Completion time (s)
    source: trials
    columns: [completion_time_s]   # failed trials keep their logged time (180 s in the original)
    summary: mean_se               # table cells: mean_se | mean_sd | median_iqr
    test: rm_anova
    better: lower
    decimals: 1
  - name: nasa_tlx
    label: NASA-TLX (/100)
    source: scores
    form: nasa_tlx
    scale: tlx_raw                 # or tlx_weighted
    summary: mean_se
    test: rm_anova
    better: lower
    decimals: 1
  - name: resets
    label: Resets per trial
    source: trials
    columns: [resets_required, resets_requested]   # summed per trial
    summary: mean_se
    test: rm_anova
    better: lower
    decimals: 2
  - name: mode_switches
    label: Mode switches per trial
    source: trials
    columns: [mode_switches]
    summary: mean_se
    test: rm_anova
    better: lower
    decimals: 1
    table: false                   # in the bar chart, not in the table
success:                      # Cochran's Q + exact McNemar
  column: success
  label: Success rate (%)
  decimals: 1
likert:                       # Friedman + Wilcoxon signed-rank per item per task
  form: likert_teleop
  items: [Confidence, Easier, Independence, Intuitive, Precision, Predictable, Undo]
  min: 1
  max: 7
likert_table: false           # true: the items' median [IQR] table (likert_table.md|tex|csv)
wilcoxon:                     # passed to scipy.stats.wilcoxon and written into the results
  method: asymptotic          # R's wilcox.test on tied data
  zero_method: wilcox
  correction: true
figures:                      # docs/analysis.md, "Figures"
  formats: [png, svg, pdf]
  dpi: 300                    # PNG only; SVG and PDF are vector
  width: 7.0                  # inches (a two-column journal page); heights follow each figure
  font_size: 8                # points, every text of every figure
  palette: okabe_ito          # colour-blind safe; or tableau_colorblind10, or [#rrggbb, ...]
  radar: true
  boxplots: [completion_time, nasa_tlx]
  bars: mode_switches
  error_bars: sd              # as the thesis draws its mode-switch bars; or se, ci95
