# tdrg's defaults for a SLURM cluster: Hydra's stock submitit_slurm launcher with one GPU per
# job (docs/cluster.md). `hydra/launcher=slurm`; change any of it on the command line, e.g.
# `hydra.launcher.partition=gpu hydra.launcher.timeout_min=720`. The stock
# `hydra/launcher=submitit_slurm` works too, with the plugin's own defaults (no GPU, 60 min).
defaults:
  - submitit_slurm

partition: null        # the cluster's default partition; set hydra.launcher.partition=<name>
timeout_min: 240       # a quick-scale sweep job takes minutes; paper scale on a GPU, up to hours
cpus_per_task: 2       # one torch thread per job (threads=1) plus the Python side; raise with threads
gpus_per_node: 1       # device=auto trains on it; trials=K stacks K seeds on this one GPU
tasks_per_node: 1      # one task per job: more would train the same job several times
mem_gb: 16             # host memory; a paper-scale classic-control dataset is well under 1 GB
array_parallelism: 64  # jobs of the sweep's job array running at once
