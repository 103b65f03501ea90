# yaml-language-server: $schema=../schema/sweep.schema.json
# The paper's articulated experiment (Fig. 7): open the microwave, zerobot (the generated mesh)
# against the oracle (the reference mesh). Each variant's articulated object is its own fitted
# mesh cut into body and door by the task's segmentation (issue 17); the transfer evaluation runs
# the policy on the reference mesh's parts, perceived through the parts it trained on. Five seeds:
# this sweep is also the "learns within 400 s" benchmark of the generated parts.
#
#   zerobot sweep sweeps/microwave.yaml -o docs/results/microwave/sweep   # resumable: run it again to go on
#   zerobot report docs/results/microwave/sweep -o docs/results/microwave
version: 1
sweep: microwave
description: OpenMicrowave, the generated mesh's parts vs the oracle's, in their own worlds and on the reference.
tasks: [../tasks/open_microwave.yaml]
variants: [zerobot, oracle_mesh]
seeds: 5
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 5
  on: [trained, transfer]
executor:
  jobs: 1
  threads_per_job: 2
