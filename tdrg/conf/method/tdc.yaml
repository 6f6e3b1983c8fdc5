# TDC, gradient-TD with a correction (Sutton et al. 2009; Maei & Sutton's GQ(0) for action
# values): a secondary linear head w tracks E[δ | s, a]; θ += 2·lr·E[δφ − γ(wᵀφ)φ̄'] and
# w += 2·lr·beta_ratio·E[(δ − wᵀφ)φ] (tdrg/training/gradients.py). model=linear, offline.
name: tdc
beta_ratio: 10.0
