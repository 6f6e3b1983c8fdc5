# Baird's residual algorithm: (1, phi); phi=0 is TD, phi=1 is RG. Sweep: method.phi=0,0.5,1
name: residual
phi: 0.5
