# Expected one-step emphatic TD (Sutton, Mahmood & White 2016): semi-gradient TD with each row
# weighted by its followon emphasis under the target policy (tdrg/training/emphatic.py).
# env=baird (a fixed target policy), model=linear, offline.
name: etd
