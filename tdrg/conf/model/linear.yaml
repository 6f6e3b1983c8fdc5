# A linear Q on the env's given features, no bias (needs env.encoding=features: env=baird).
name: linear
