# yaml-language-server: $schema=../schema/sweep.schema.json
# The paper's articulated experiment (Fig. 7): open the microwave, zerobot against the oracle
# mesh. Today both variants simulate the given URDF (the articulation's physics does not come from
# either mesh yet), so only the evaluation in the trained world is defined: the transfer
# evaluation needs a rigid object.
#
#   zerobot sweep sweeps/microwave.yaml -o docs/results/microwave/sweep   # resumable: run it again to go on
#   zerobot report docs/results/microwave/sweep -o docs/results/microwave
version: 1
sweep: microwave
description: OpenMicrowave, zerobot vs the oracle mesh.
tasks: [../tasks/open_microwave.yaml]
variants: [zerobot, oracle_mesh]
seeds: 3
time_limit_s: 400
evaluation:
  envs: 256
  episodes: 5
  on: [trained]
executor:
  jobs: 1
  threads_per_job: 2
