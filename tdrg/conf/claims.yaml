# The paper's quantitative claims, as data: `make report` turns each into a verdict
# (reproduced / contradicted / inconclusive / not run). Nothing else in tdrg may hard-code a
# paper number. Loaded and checked by tdrg/claims.py; the kinds and the per-run quantities are
# defined there (docs/experiments.md lists every claim with its experiment).
#
# Every claim: id, experiment (the `tdrg.experiment` tag of its runs), figure (F1-F11), text
# (the paper's words), kind, and what the kind needs:
# - paired: `metric` of method `a` minus method `b`, paired by seed; `direction` greater|less.
#     With `per: alpha`, per noise scale of the robustness curve, and `share`: the fraction of
#     the alphas at which the direction must hold.
# - count: runs of `method` whose `condition` (a pandas expression over per-run quantities)
#     holds; `paper: {k, n}`.
# - value: mean of `metric` over runs of `method` (where `condition`, if given) against the
#     paper's value `paper`; `scale: log10` compares orders of magnitude.
# - trend: `metric`'s change over training in runs of `method` (`late` minus `early` half
#     means); `direction` decreasing|increasing.
# `select` narrows the runs: `stage: second` keeps continuation runs (tdrg.init_run set),
# `stage: first` the others (default: all).
claims:
  # --- Fig. 2: accumulated reward during training, four envs -------------------------------
  - id: td_more_reward_gridworld
    experiment: td_vs_rg_gridworld
    figure: F2
    text: "TD gets more accumulated reward than RG (Grid World)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
  - id: td_more_reward_cartpole
    experiment: td_vs_rg_cartpole
    figure: F2
    text: "TD gets more accumulated reward than RG (Cart Pole)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
  - id: td_more_reward_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F2
    text: "TD gets more accumulated reward than RG (Mountain Car)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
  - id: td_more_reward_acrobot
    experiment: td_vs_rg_acrobot
    figure: F2
    text: "TD gets more accumulated reward than RG (Acrobot)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
  - id: rg_reward_falls_gridworld
    experiment: td_vs_rg_gridworld
    figure: F2
    text: "RG's Grid World reward falls over training"
    kind: trend
    metric: reward
    method: rg
    direction: decreasing
  # --- Fig. 3: robustness ------------------------------------------------------------------
  - id: td_more_robust_gridworld
    experiment: td_vs_rg_gridworld
    figure: F3
    text: "TD's reward is at least RG's at almost every perturbation alpha (Grid World)"
    kind: paired
    metric: robust_reward
    per: alpha
    share: 0.8
    a: td
    b: rg
    direction: greater_equal
  - id: td_more_robust_cartpole
    experiment: td_vs_rg_cartpole
    figure: F3
    text: "TD's reward is at least RG's at almost every perturbation alpha (Cart Pole)"
    kind: paired
    metric: robust_reward
    per: alpha
    share: 0.8
    a: td
    b: rg
    direction: greater_equal
  # --- Fig. 4: Grid World from one init ----------------------------------------------------
  - id: rg_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "RG's final loss is about 1e-9"
    kind: value
    metric: final_loss
    method: rg
    paper: 1.0e-9
    scale: log10
  - id: td_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "TD's final loss is about 1e-5"
    kind: value
    metric: final_loss
    method: td
    paper: 1.0e-5
    scale: log10
  - id: rg_values_at_threshold_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "RG's non-terminal values sit at about -0.2 = r_s / (1 - gamma)"
    kind: value
    metric: V_nonterminal_mean
    method: rg
    condition: "regime_bad == 1"
    paper: -0.2
  - id: rg_goal_value_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "RG's goal value falls to about -1.26 ((c - r_T) / gamma = -1.263)"
    kind: value
    metric: V_goal
    method: rg
    condition: "regime_bad == 1"
    paper: -1.26
  - id: rg_bad_count_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "38 of 80 RG trials learn a bad policy"
    kind: count
    method: rg
    condition: "goal_reached == 0"
    paper: {k: 38, n: 80}
  - id: td_bad_count_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "0 of 80 TD trials learn a bad policy"
    kind: count
    method: td
    condition: "goal_reached == 0"
    paper: {k: 0, n: 80}
  # --- Fig. 5: gamma 0.85 ------------------------------------------------------------------
  - id: rg_at_threshold_gamma085
    experiment: gridworld_gamma085
    figure: F5
    text: "At gamma 0.85, RG's non-terminal values sit at about -0.066"
    kind: value
    metric: V_nonterminal_mean
    method: rg
    paper: -0.0667
  - id: td_above_threshold_gamma085
    experiment: gridworld_gamma085
    figure: F5
    text: "At gamma 0.85, TD's non-terminal values are above the threshold"
    kind: count
    method: td
    condition: "V_nonterminal_mean > threshold"
    paper: {k: 1, n: 1}
  # --- Fig. 7: RG -> TD ----------------------------------------------------------------------
  - id: rg_then_td_leaves_bad_regime
    experiment: rg_then_td
    figure: F7
    text: "TD continued from an RG model leaves the bad regime"
    kind: count
    method: td
    select: {stage: second}
    condition: "regime_bad == 0"
    paper: {k: 1, n: 1}
  - id: rg_then_td_loss_spike
    experiment: rg_then_td
    figure: F7
    text: "The loss jumps at the start of the TD continuation"
    kind: count
    method: td
    select: {stage: second}
    condition: "loss_max_early > 10 * parent_final_loss"
    paper: {k: 1, n: 1}
  # --- Fig. 8: Cart Pole regimes -------------------------------------------------------------
  - id: rg_above_threshold_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "RG's V_pT and V_T are above 7.69 in 9 of 10 trials"
    kind: count
    method: rg
    condition: "V_pT > threshold and V_T > threshold"
    paper: {k: 9, n: 10}
  - id: td_vpt_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "TD's V_pT is about -30"
    kind: value
    metric: V_pT
    method: td
    paper: -30.0
  - id: td_vt_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "TD's V_T is below -30"
    kind: count
    method: td
    condition: "V_T < -30"
    paper: {k: 10, n: 10}
  - id: td_vo_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "TD's V_O is about 7"
    kind: value
    metric: V_O
    method: td
    paper: 7.0
  - id: td_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "TD's mean final loss is 0.138"
    kind: value
    metric: final_loss
    method: td
    paper: 0.138
  - id: rg_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "RG's mean final loss is 0.017"
    kind: value
    metric: final_loss
    method: rg
    paper: 0.017
  - id: probe_pre_terminal_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "The RG trial with V_pT < 7.69: 24 of 100 pre-terminal values above 7.69"
    kind: value
    metric: probe_pre_terminal_above
    method: rg
    condition: "V_pT < threshold"
    paper: 24.0
  - id: probe_terminal_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "The RG trial with V_pT < 7.69: 66 of 100 terminal values above 7.69"
    kind: value
    metric: probe_terminal_above
    method: rg
    condition: "V_pT < threshold"
    paper: 66.0
  # --- Fig. 9: Cart Pole, gamma 0.8 ----------------------------------------------------------
  - id: rg_above_threshold_gamma08
    experiment: cartpole_gamma08
    figure: F9
    text: "At gamma 0.8, RG's V_pT is above 5 in 9 of 10 trials"
    kind: count
    method: rg
    condition: "V_pT > threshold"
    paper: {k: 9, n: 10}
  - id: td_vo_gamma08
    experiment: cartpole_gamma08
    figure: F9
    text: "At gamma 0.8, TD's V_O is about 4"
    kind: value
    metric: V_O
    method: td
    paper: 4.0
  # --- Fig. 10: Cart Pole online -------------------------------------------------------------
  - id: td_online_cartpole
    experiment: cartpole_online
    figure: F10
    text: "Online, TD has V_pT < 7.69 in 20 of 20 trials"
    kind: count
    method: td
    condition: "V_pT < threshold"
    paper: {k: 20, n: 20}
  - id: rg_online_cartpole
    experiment: cartpole_online
    figure: F10
    text: "Online, 3 of 20 RG trials are near-good (V_pT < 7.69)"
    kind: count
    method: rg
    condition: "V_pT < threshold"
    paper: {k: 3, n: 20}
  # --- Fig. 11: backward-semi gradient -------------------------------------------------------
  - id: bsg_values_fall
    experiment: bsg_gridworld
    figure: F11
    text: "Under the backward-semi gradient every state value falls"
    kind: trend
    metric: V_nonterminal_mean
    method: bsg
    direction: decreasing
  - id: bsg_loss_rises_late
    experiment: bsg_gridworld
    figure: F11
    text: "Under the backward-semi gradient the loss rises late in training"
    kind: trend
    metric: loss
    method: bsg
    direction: increasing
  - id: bsg_traps_highest
    experiment: bsg_gridworld
    figure: F11
    text: "The three traps end with the three highest values and the goal with the lowest"
    kind: count
    method: bsg
    condition: "traps_highest == 1 and goal_lowest == 1"
    paper: {k: 1, n: 1}
