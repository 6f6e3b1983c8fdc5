# The paper's quantitative claims, as data: `make report` turns each into a verdict per group of
# runs whose config is the claim's experiment (reproduced / contradicted / inconclusive / not
# run). Nothing else in tdrg may hard-code a paper number. Loaded and checked by
# tdrg/report/claims.py; the rules are stated in docs/report.md.
#
# Every claim: id, experiment (the preset whose config the runs must have), figure, text (the
# paper's sentence), kind, and what the kind needs:
# - value: "about X": `metric` of `method` (where `condition`) is equivalent to `paper` within
#     `tol` (or `log_tol` decades with `scale: log10`); the tolerance's reason beside it.
# - paired: `metric` of `a` vs `b` on runs sharing seed and init fingerprint, `direction`
#     greater | less | greater_equal (non-inferiority, with `margin`); `scale: log10` optional.
#     The median difference, by the exact sign test. Every greater / less claim declares
#     `sesoi: {value, reason}`, its smallest effect of interest (in the metric's units): it is
#     contradicted when the median is significantly below it; a non-inferiority margin is its
#     own SESOI.
# - joint: per pair (same seed and init), every one of `events` ({metric, direction, scale}: a's
#     metric greater / less than b's) at once; the count of pairs showing all of them against
#     `sesoi.value`, the smallest share of pairs of interest (exact binomial).
# - association: within a group, every run: Spearman's rho of `metric` and `outcome`,
#     `direction` greater (rho > 0) | less; permutation test.
# - mcnemar: `condition` holds more often under `a` than under `b` on the same inits;
#     `paper: {a: [k, n], b: [k, n]}` (used for --plan).
# - rate: k of n runs of `method` meet `condition` against the paper's `paper: {k, n}`.
# - all: every run meets `condition` (the paper's k = n, or its "0 of n" stated positively).
# - typical: the paper's one example (`paper: {k: 1, n: 1}`): most runs show `condition`.
# - trend: `metric`'s late-minus-early change over training, `direction`.
# - conjunction: every claim `of` holds (same code version).
# `failed`: a diverged (FAILED) run is a run that does not meet the condition (fail, the
# default), one that does (meet: a diverged run learnt no good policy), or left out (exclude).
# `budget: paper` (or `mid`): the claim's number is set by the training budget (a final loss,
# TD's V_O and the regimes read from it): runs below paper (mid) scale are shown beside the
# paper's number as "not comparable", never judged (docs/report.md).
# `select: {stage: second}` keeps continuation runs (tdrg.init_run set), `first` the others.
claims:
  # --- the central thesis: a lower loss and a worse policy, from the same init ----------------
  - id: central_thesis_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "RG's loss is around 1e-9 and RG learns a bad policy, TD's loss is around 1e-5 and TD learns a good policy. This means lower loss does not indicate a better policy (same init)"
    kind: joint
    a: rg
    b: td
    events:
      - {metric: final_loss, direction: less, scale: log10}
      - {metric: final_reward, direction: less}
    sesoi:
      value: 0.2
      reason: "the paper's 38 of 80 RG bad policies against 0 of 80 TD put RG's policy worse in about 0.475 of pairs (95 % Clopper-Pearson [0.36, 0.59]), its example with the lower loss; a fifth of pairs is the report's exception bound (stats.EXCEPTION_BOUND): below it the thesis would rest on exceptions"
  - id: central_thesis_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "RG also has a lower loss ... Same as the Grid World problem, RG learns a bad policy with a lower loss (Cart Pole)"
    kind: joint
    a: rg
    b: td
    events:
      - {metric: final_loss, direction: less, scale: log10}
      - {metric: final_reward, direction: less}
    sesoi:
      value: 0.5
      reason: "the paper says RG always learns a bad policy on Cart Pole and has the lower loss (9 of 10 RG runs in the bad regime): the joint event should hold in most pairs, the typical rule's one half"
  - id: loss_not_policy_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "Lower loss does not indicate a better policy: over every run of the group (TD and RG), a lower final loss ranks with a lower final reward (Spearman rho of log10 final loss and final reward > 0; contradicted if < 0, a loss that indicates the policy as in supervised learning)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: final_reward
    direction: greater
  - id: loss_not_policy_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "RG learns a bad policy with a lower loss: over every run of the group (TD and RG), a lower final loss ranks with a lower final reward (Spearman rho of log10 final loss and final reward > 0; contradicted if < 0)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: final_reward
    direction: greater
  - id: rg_lower_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "RG's loss is around 1e-9 ... TD's loss is around 1e-5: RG's final loss is lower, pair by pair (Grid World)"
    kind: paired
    metric: final_loss
    scale: log10
    a: rg
    b: td
    direction: less
    sesoi:
      value: 0.301
      reason: "a factor of 2 (0.301 decades), the report's tolerance for a printed loss: a smaller gap is within what the report calls the same loss"
  - id: rg_lower_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "Besides, RG also has a lower loss shown in Figure 8 (c) (Cart Pole)"
    kind: paired
    metric: final_loss
    scale: log10
    a: rg
    b: td
    direction: less
    sesoi:
      value: 0.301
      reason: "a factor of 2 (0.301 decades), the report's tolerance for a printed loss: a smaller gap is within what the report calls the same loss"
  - id: rg_more_bad_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "We empirically find that the RG method is more likely to learn a policy in a bad regime (Grid World: 38 of 80 RG, 0 of 80 TD)"
    kind: mcnemar
    a: rg
    b: td
    condition: "goal_reached == 0"
    failed: meet  # a diverged run learnt no good policy
    paper: {a: [38, 80], b: [0, 80]}
  - id: rg_more_bad_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "RG is more likely to learn a policy in a bad regime (Cart Pole: RG 9 of 10 above 7.69, TD's models in the good regime)"
    kind: mcnemar
    budget: mid  # set by the training budget: judged at mid or paper scale (mid Cart Pole trains TD to the paper's loss)
    a: rg
    b: td
    condition: "regime_bad == 1"
    failed: meet
    paper: {a: [9, 10], b: [0, 10]}
  - id: td_outperforms_all_four
    experiment: td_vs_rg_gridworld
    figure: F2
    text: "We show their performance in four different environments, TD outperforms RG in all environments"
    kind: conjunction
    of: [td_more_reward_gridworld, td_more_reward_cartpole, td_more_reward_mountaincar, td_more_reward_acrobot]
  # --- Fig. 2: accumulated reward during training, four envs -------------------------------
  - id: td_more_reward_gridworld
    experiment: td_vs_rg_gridworld
    figure: F2
    text: "The TD method clearly learns a better policy during training in all four environments (Grid World)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 0.15
      reason: "5 % of the env's return range [-1.99, 1] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: td_more_reward_cartpole
    experiment: td_vs_rg_cartpole
    figure: F2
    text: "The TD method clearly learns a better policy during training in all four environments (Cart Pole)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 25
      reason: "5 % of the env's return range [-5, 500] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: td_more_reward_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F2
    text: "The TD method clearly learns a better policy during training in all four environments (Mountain Car)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 50
      reason: "5 % of the env's return range [-1000, 1] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: td_more_reward_acrobot
    experiment: td_vs_rg_acrobot
    figure: F2
    text: "The TD method clearly learns a better policy during training in all four environments (Acrobot)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 25
      reason: "5 % of the env's return range [-500, 0] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: rg_reward_falls_gridworld
    experiment: td_vs_rg_gridworld
    figure: F2
    text: "The accumulated reward of RG in Figure 2 (a) decreases along with training"
    kind: trend
    metric: reward
    method: rg
    direction: decreasing
  # --- Fig. 3: robustness, the reward under parameter noise at each alpha > 0 ----------------
  # The paper defines robustness as the decrement of the reward after perturbation, but what it
  # compares is the reward at each noise scale: "TD have higher accumulated rewards than RG at
  # almost all the noise scales ... that is, TD is more robust". A decrement R(0) - R(alpha) is
  # never compared (with RG at the reward floor TD's decrement is bound to be larger), and
  # alpha = 0 is no perturbation: each pair is compared at every alpha > 0 (stats.ALMOST).
  - id: td_more_robust_gridworld
    experiment: td_vs_rg_gridworld
    figure: F3
    text: "At almost all alpha's, models learned by TD have higher accumulated rewards, that is, TD is more robust (Grid World: in most pairs, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_gridworld
    experiment: td_vs_rg_gridworld
    figure: F3
    text: "All the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales (Grid World: in every pair, exceptions below 0.2, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_cartpole
    experiment: td_vs_rg_cartpole
    figure: F3
    text: "At almost all alpha's, models learned by TD have higher accumulated rewards, that is, TD is more robust (Cart Pole: in most pairs, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_cartpole
    experiment: td_vs_rg_cartpole
    figure: F3
    text: "All the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales (Cart Pole: in every pair, exceptions below 0.2, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F3
    text: "At almost all alpha's, models learned by TD have higher accumulated rewards, that is, TD is more robust (Mountain Car: in most pairs, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F3
    text: "All the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales (Mountain Car: in every pair, exceptions below 0.2, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_acrobot
    experiment: td_vs_rg_acrobot
    figure: F3
    text: "At almost all alpha's, models learned by TD have higher accumulated rewards, that is, TD is more robust (Acrobot: in most pairs, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_acrobot
    experiment: td_vs_rg_acrobot
    figure: F3
    text: "All the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales (Acrobot: in every pair, exceptions below 0.2, TD's reward under noise is above RG's at 80 % or more of the alphas > 0)"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_all_four
    experiment: td_vs_rg_gridworld
    figure: F3
    text: "Then we introduce noise to parameters to show that models learned by TD are more robust (all four environments)"
    kind: conjunction
    of: [td_more_robust_gridworld, td_more_robust_cartpole, td_more_robust_mountaincar, td_more_robust_acrobot]
  # --- Fig. 4: Grid World from one init ----------------------------------------------------
  - id: rg_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "The loss in Figure 4 (e) is around 1e-9"
    kind: value
    budget: paper  # set by the training budget: judged at paper scale only
    metric: final_loss
    method: rg
    paper: 1.0e-9
    scale: log10
    log_tol: 1.0  # "around 1eX": within one decade
  - id: td_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "The good policy learned by TD in Figure 4 (b) and the loss around 1e-5 in (f)"
    kind: value
    budget: paper  # set by the training budget: judged at paper scale only
    metric: final_loss
    method: td
    paper: 1.0e-5
    scale: log10
    log_tol: 1.0  # "around 1eX": within one decade
  - id: rg_values_at_threshold_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "For all states except terminal states, the value is around -0.2 in the bad regime (every non-terminal state of every RG run with a bad policy within ±0.02 of -0.2)"
    kind: all
    method: rg
    given: "goal_reached == 0"  # the policy outcome, not the value regime (that is circular)
    condition: "V_nonterminal_min > -0.22 and V_nonterminal_max < -0.18"  # the regime rule's own margin, 0.1 |c| (docs/regimes.md), on every state
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 4 c), stated of the bad regime
  - id: rg_goal_value_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "In the bad regime the goal's value falls to (c - r_T) / gamma = -1.263 (RG runs with a bad policy)"
    kind: value
    metric: V_goal
    method: rg
    condition: "goal_reached == 0"
    paper: -1.263
    tol: 0.13  # 10 % of the value, the regime rule's relative margin
  - id: rg_bad_count_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "38 of 80 RG trials learn a bad policy"
    kind: rate
    method: rg
    condition: "goal_reached == 0"
    failed: meet  # a diverged run learnt no good policy
    paper: {k: 38, n: 80}
  - id: td_bad_count_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "0 of 80 TD trials learn a bad policy (every TD run reaches the goal)"
    kind: all
    method: td
    condition: "goal_reached == 1"
    paper: {k: 80, n: 80}
  # --- Fig. 5: gamma 0.85 ------------------------------------------------------------------
  - id: rg_at_threshold_gamma085
    experiment: gridworld_gamma085
    figure: F5
    text: "In (c), all the states other than the terminal state reach a value around r_t / (1 - gamma) = -0.066, which is a bad policy regime (every non-terminal state of every RG run with a bad policy within ±0.0067 of -0.0667)"
    kind: all
    method: rg
    given: "goal_reached == 0"
    condition: "V_nonterminal_min > -0.0734 and V_nonterminal_max < -0.0600"  # the regime rule's margin, 0.1 |c|, on every state
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 5 c)
  - id: td_above_threshold_gamma085
    experiment: gridworld_gamma085
    figure: F5
    text: "In (h), all the states are larger than -0.066, which is a good policy regime"
    kind: typical
    method: td
    condition: "V_nonterminal_min > threshold"
    paper: {k: 1, n: 1}
  # --- Fig. 6: Grid World online, "similar to Figure 4" -----------------------------------
  - id: online_rg_lower_loss_gridworld
    experiment: gridworld_online
    figure: F6
    text: "Online Grid World: the result is similar to Figure 4 (RG's final loss lower than TD's on the same init)"
    kind: paired
    metric: final_loss
    scale: log10
    a: rg
    b: td
    direction: less
    sesoi:
      value: 0.301
      reason: "a factor of 2 (0.301 decades), the report's tolerance for a printed loss: a smaller gap is within what the report calls the same loss"
  - id: online_rg_values_at_threshold_gridworld
    experiment: gridworld_online
    figure: F6
    text: "Online Grid World: the result is similar to Figure 4. The argument for a policy regime still holds (every non-terminal state of every RG run with a bad policy within ±0.02 of -0.2)"
    kind: all
    method: rg
    given: "goal_reached == 0"
    condition: "V_nonterminal_min > -0.22 and V_nonterminal_max < -0.18"  # the regime rule's margin, 0.1 |c|, on every state
    paper: {k: 1, n: 1}  # "similar to Figure 4": its one example
  - id: online_td_good_policy_gridworld
    experiment: gridworld_online
    figure: F6
    text: "Online Grid World: the result is similar to Figure 4 (TD learns a good policy)"
    kind: typical
    method: td
    condition: "goal_reached == 1"
    paper: {k: 1, n: 1}
  # --- Fig. 7: RG -> TD ----------------------------------------------------------------------
  - id: rg_then_td_leaves_bad_regime
    experiment: rg_then_td
    figure: F7
    text: "The TD method jumps out of the bad policy regime learned by the RG method and enters the good policy regime"
    kind: typical
    method: td
    select: {stage: second}
    condition: "regime_bad == 0"
    paper: {k: 1, n: 1}
  - id: rg_then_td_reaches_goal
    experiment: rg_then_td
    figure: F7
    text: "TD learns a good policy ... it jumps out of the bad policy and learns a good policy"
    kind: typical
    method: td
    select: {stage: second}
    condition: "goal_reached == 1"
    paper: {k: 1, n: 1}
  - id: rg_then_td_loss_spike
    experiment: rg_then_td
    figure: F7
    text: "At the beginning of these two figures, the loss and state value increase dramatically"
    kind: typical
    method: td
    select: {stage: second}
    # the early maximum over the higher of RG's final loss and TD's own final level: above
    # TD's settled level, so a TD run that merely sits above RG's 1e-9 does not pass
    condition: "loss_spike_ratio > 10"
    paper: {k: 1, n: 1}
  # --- Fig. 8: Cart Pole regimes -------------------------------------------------------------
  - id: rg_above_threshold_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "Nine of ten times V_pT and V_T obtained by RG is larger than 7.6923"
    kind: rate
    method: rg
    condition: "V_pT > threshold and V_T > threshold"
    paper: {k: 9, n: 10}
  - id: td_good_regime_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "Models learned by TD are in the good policy regime"
    kind: all
    budget: mid  # set by the training budget: judged at mid or paper scale (mid Cart Pole trains TD to the paper's loss)
    method: td
    condition: "regime_bad == 0"
    paper: {k: 10, n: 10}
  - id: td_vpt_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "For all the models learned by TD, V_pT are around -30 (every TD model's V_pT within ±5 of -30)"
    kind: all
    budget: mid  # set by the training budget: -28 at quick (loss 1.5), -62 at mid (loss 0.19), seeds 10-23
    method: td
    condition: "V_pT > -35 and V_pT < -25"  # "around -30" printed to the nearest ten; ±5 rounds to it
    paper: {k: 10, n: 10}
  - id: td_vt_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "V_T are less than -30"
    kind: all
    method: td
    condition: "V_T < -30"
    paper: {k: 10, n: 10}
  - id: td_vo_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "and V_O are around 7 (every TD model's V_O within ±1 of 7)"
    kind: all
    budget: mid  # set by the training budget: judged at mid or paper scale (mid Cart Pole trains TD to the paper's loss)
    method: td
    condition: "V_O > 6 and V_O < 8"  # Fig. 10 calls 6 to 7 "around 6 and 7": one unit
    paper: {k: 10, n: 10}
  - id: td_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "The mean loss for TD is 0.138"
    kind: value
    budget: mid  # set by the training budget: judged at mid or paper scale (mid Cart Pole trains TD to the paper's loss)
    metric: final_loss
    method: td
    paper: 0.138
    scale: log10
    log_tol: 0.301  # a printed mean: within a factor of 2 (log10 2 = 0.301)
  - id: rg_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "The mean loss for TD is 0.138 and 0.017 for RG"
    kind: value
    budget: paper  # set by the training budget: judged at paper scale only
    metric: final_loss
    method: rg
    paper: 0.017
    scale: log10
    log_tol: 0.301  # a printed mean: within a factor of 2
  - id: probe_pre_terminal_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "The remaining one has V_pT < 7.6923 ... 24 ... times the pre-terminal state values ... are larger than 7.6923 in 100 random play sequence data"
    kind: value
    metric: probe_pre_terminal_above
    method: rg
    condition: "V_pT < threshold"
    paper: 24.0
    tol: 10.0  # a count of 100: about two binomial sd (sqrt(100 * 0.24 * 0.76) = 4.3)
  - id: probe_terminal_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    text: "The remaining one has V_pT < 7.6923 ... 66 times ... the terminal state values are larger than 7.6923 in 100 random play sequence data"
    kind: value
    metric: probe_terminal_above
    method: rg
    condition: "V_pT < threshold"
    paper: 66.0
    tol: 10.0  # a count of 100: about two binomial sd (4.7)
  # --- Fig. 9: Cart Pole, gamma 0.8 ----------------------------------------------------------
  - id: rg_above_threshold_gamma08
    experiment: cartpole_gamma08
    figure: F9
    text: "In (b), however, nine of ten V_pT larger than 5"
    kind: rate
    method: rg
    condition: "V_pT > threshold"
    paper: {k: 9, n: 10}
  - id: td_vo_gamma08
    experiment: cartpole_gamma08
    figure: F9
    text: "When gamma = 0.8, the good policy regime is defined as: V_O around r_t / (1 - gamma) = 5 (the paper's 4 is under-training: 'the loss is not small enough')"
    kind: value
    budget: paper  # set by the training budget: judged at paper scale only
    metric: V_O
    method: td
    paper: 5.0
    tol: 1.0  # one unit, as "around 7" above; the paper's own 4 sits on the edge
  - id: td_vpt_gamma08
    experiment: cartpole_gamma08
    figure: F9
    text: "But V_pT in (c) is small enough (V_pT far smaller than 5)"
    kind: all
    method: td
    condition: "regime_VpT_below == 1"  # V_pT < c - |c| = 0: "far smaller" (docs/regimes.md)
    paper: {k: 10, n: 10}
  # --- Fig. 10: Cart Pole online -------------------------------------------------------------
  - id: td_online_cartpole
    experiment: cartpole_online
    figure: F10
    text: "In (c), ... V_pT all smaller than r_t / (1 - gamma) = 7.6923, which is in good policy regime"
    kind: all
    method: td
    condition: "V_pT < threshold"
    paper: {k: 20, n: 20}
  - id: td_vo_online_cartpole
    experiment: cartpole_online
    figure: F10
    text: "In (c), all the V_O is around 6 and 7"
    kind: all
    budget: paper  # set by the training budget: judged at paper scale only
    method: td
    condition: "V_O > 5.5 and V_O < 7.5"  # "around 6 and 7": within half a unit of [6, 7]
    paper: {k: 20, n: 20}
  - id: rg_online_cartpole
    experiment: cartpole_online
    figure: F10
    text: "In (b), there are three times V_O around 7 and V_pT < 7.6923"
    kind: rate
    method: rg
    condition: "V_pT < threshold and V_O > 6 and V_O < 8"  # "around 7": one unit, as above
    paper: {k: 3, n: 20}
  # --- Fig. 11: backward-semi gradient (one run shown) --------------------------------------
  - id: bsg_values_fall
    experiment: bsg_gridworld
    figure: F11
    text: "(a) shows all the state values decreasing along with training"
    kind: typical
    method: bsg
    condition: "V_all_fall == 1"  # every cell's late-half mean below its early-half mean
    paper: {k: 1, n: 1}
  - id: bsg_loss_rises_late
    experiment: bsg_gridworld
    figure: F11
    text: "(b) shows the training loss and it is increasing in the latter stage"
    kind: typical
    method: bsg
    condition: "loss_rises_late == 1"  # final loss > 2 x its minimum, the minimum before 80 %
    paper: {k: 1, n: 1}
  - id: bsg_traps_highest
    experiment: bsg_gridworld
    figure: F11
    text: "The three penalty states ... have the top three values among all the states"
    kind: typical
    method: bsg
    condition: "traps_highest == 1"
    paper: {k: 1, n: 1}
  - id: bsg_goal_lowest
    experiment: bsg_gridworld
    figure: F11
    text: "And the goal state, which has a positive reward, has the lowest value"
    kind: typical
    method: bsg
    condition: "goal_lowest == 1"
    paper: {k: 1, n: 1}
  # --- beyond the paper: the textbook counterpoints, judged by the same rules (docs/report.md)
  - id: baird_td_diverges
    experiment: baird
    figure: B1
    text: "Baird 1995; Sutton & Barto 2018 §11.2: on Baird's star, off-policy semi-gradient TD's weights grow without bound (the weights and the loss both grow)"
    kind: conjunction
    of: [baird_td_weights_grow, baird_td_loss_grows]
  - id: baird_td_weights_grow
    experiment: baird
    figure: B1
    text: "Sutton & Barto 2018 §11.2 (Fig. 11.2): with the classic linear features and the expected update, semi-gradient TD's weights grow without bound (here: to over 1000 times their initial norm within the run)"
    kind: all
    method: td
    condition: "weight_growth > 1000"
    failed: meet  # the guard stops a Baird run only on NaN/inf: its weights overflowed
    paper: {k: 1, n: 1}  # the textbook's one figure: every init diverges
  - id: baird_td_loss_grows
    experiment: baird
    figure: B1
    text: "Baird 1995: TD's Bellman residual on the star grows with its weights (log10 loss, late half minus early half, increasing)"
    kind: trend
    metric: loss
    method: td
    direction: increasing
  - id: baird_rg_converges
    experiment: baird
    figure: B1
    text: "Baird 1995: residual gradient converges on the star: its loss falls toward 0 and its weights stay bounded"
    kind: conjunction
    of: [baird_rg_loss_falls, baird_rg_weights_bounded]
  - id: baird_rg_loss_falls
    experiment: baird
    figure: B1
    text: "Baird 1995: residual gradient's Bellman residual on the star falls toward 0 (log10 loss, late half minus early half, decreasing)"
    kind: trend
    metric: loss
    method: rg
    direction: decreasing
  - id: baird_rg_weights_bounded
    experiment: baird
    figure: B1
    text: "Baird 1995: residual gradient's weights stay bounded on the star (final norm under twice the initial: gradient descent on RG's convex quadratic at a stable step never leaves the initial norm)"
    kind: all
    method: rg
    condition: "weight_growth < 2"
    paper: {k: 1, n: 1}  # Baird's one run
  - id: slip_rg_farther_p01
    experiment: gridworld_slip
    figure: B3
    text: "Sutton & Barto 2018 §11.5: in a stochastic MDP single-sample RG minimises E[δ²], not the Bellman error, and converges to the wrong values: at slip 0.1 RG's distance to V* (max over non-terminal cells) is larger than TD's, pair by pair"
    kind: paired
    metric: vstar_distance_mdp
    a: rg
    b: td
    direction: greater
    sesoi:
      value: 0.05
      reason: "5 % of the goal reward r_G = 1, the margin of the RG-DS claims beside it"
  - id: slip_rg_ds_near_td_p01
    experiment: gridworld_slip
    figure: B3
    text: "Baird 1995; Sutton & Barto 2018 §11.5: with double sampling RG's gradient is unbiased for the Bellman error: at slip 0.1 its distance to V* stays near TD's (not more than 0.05 above it, pair by pair)"
    kind: paired
    metric: vstar_distance_mdp
    a: td
    b: rg_ds
    direction: greater_equal
    margin: 0.05  # 5 % of the goal reward r_G = 1
  - id: slip_td_policy_optimal_p01
    experiment: gridworld_slip
    figure: B3
    text: "Sutton & Barto 2018 §11.5: TD's greedy policy is optimal under slip 0.1: its success rate over 1000 stochastic episodes is within 0.05 of the optimal policy's (value iteration on the known model)"
    kind: all
    method: td
    condition: "slip_success_gap < 0.05"  # two rates of 1000 episodes near 0.9 differ by ~0.013 sd: 0.05 is ~4 sd
    paper: {k: 1, n: 1}  # the textbook's statement
  - id: slip_rg_farther_p02
    experiment: gridworld_slip_p02
    figure: B3
    text: "Sutton & Barto 2018 §11.5: in a stochastic MDP single-sample RG minimises E[δ²], not the Bellman error, and converges to the wrong values: at slip 0.2 RG's distance to V* (max over non-terminal cells) is larger than TD's, pair by pair"
    kind: paired
    metric: vstar_distance_mdp
    a: rg
    b: td
    direction: greater
    sesoi:
      value: 0.05
      reason: "5 % of the goal reward r_G = 1, the margin of the RG-DS claims beside it"
  - id: slip_rg_ds_near_td_p02
    experiment: gridworld_slip_p02
    figure: B3
    text: "Baird 1995; Sutton & Barto 2018 §11.5: with double sampling RG's gradient is unbiased for the Bellman error: at slip 0.2 its distance to V* stays near TD's (not more than 0.05 above it, pair by pair)"
    kind: paired
    metric: vstar_distance_mdp
    a: td
    b: rg_ds
    direction: greater_equal
    margin: 0.05  # 5 % of the goal reward r_G = 1
  - id: slip_td_policy_optimal_p02
    experiment: gridworld_slip_p02
    figure: B3
    text: "Sutton & Barto 2018 §11.5: TD's greedy policy is optimal under slip 0.2: its success rate over 1000 stochastic episodes is within 0.05 of the optimal policy's (value iteration on the known model)"
    kind: all
    method: td
    condition: "slip_success_gap < 0.05"  # two rates of 1000 episodes near 0.9 differ by ~0.013 sd: 0.05 is ~4 sd
    paper: {k: 1, n: 1}  # the textbook's statement
  - id: slip_rg_farther_p03
    experiment: gridworld_slip_p03
    figure: B3
    text: "Sutton & Barto 2018 §11.5: in a stochastic MDP single-sample RG minimises E[δ²], not the Bellman error, and converges to the wrong values: at slip 0.3 RG's distance to V* (max over non-terminal cells) is larger than TD's, pair by pair"
    kind: paired
    metric: vstar_distance_mdp
    a: rg
    b: td
    direction: greater
    sesoi:
      value: 0.05
      reason: "5 % of the goal reward r_G = 1, the margin of the RG-DS claims beside it"
  - id: slip_rg_ds_near_td_p03
    experiment: gridworld_slip_p03
    figure: B3
    text: "Baird 1995; Sutton & Barto 2018 §11.5: with double sampling RG's gradient is unbiased for the Bellman error: at slip 0.3 its distance to V* stays near TD's (not more than 0.05 above it, pair by pair)"
    kind: paired
    metric: vstar_distance_mdp
    a: td
    b: rg_ds
    direction: greater_equal
    margin: 0.05  # 5 % of the goal reward r_G = 1
  - id: slip_td_policy_optimal_p03
    experiment: gridworld_slip_p03
    figure: B3
    text: "Sutton & Barto 2018 §11.5: TD's greedy policy is optimal under slip 0.3: its success rate over 1000 stochastic episodes is within 0.05 of the optimal policy's (value iteration on the known model)"
    kind: all
    method: td
    condition: "slip_success_gap < 0.05"  # two rates of 1000 episodes near 0.9 differ by ~0.013 sd: 0.05 is ~4 sd
    paper: {k: 1, n: 1}  # the textbook's statement
