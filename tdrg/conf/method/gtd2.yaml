# GTD2 (Sutton et al. 2009): θ += 2·lr·E[(wᵀφ)(φ − γφ̄')], w as TDC's; model=linear, offline.
name: gtd2
beta_ratio: 10.0
