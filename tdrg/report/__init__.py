"""`python -m tdrg.report`: the paper's figures and a verdict on each claim, from the store alone.

query.py reads the store (one search_runs, bulk metric histories), quantities.py turns runs into
the per-run quantities claims name, stats.py holds the statistics, verdicts.py judges each
claim of conf/claims.yaml, figures.py draws F1-F11, html.py writes index.html (docs/report.md).
"""
