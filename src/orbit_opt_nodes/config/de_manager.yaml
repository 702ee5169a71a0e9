# ros2 run orbit_opt_nodes de_manager --ros-args --params-file config/de_manager.yaml
de_manager:
  ros__parameters:
    max_population: 1000          # requests with a larger DE population are refused
    max_evaluations: 50000000     # population x (generations + 1) x restarts limit per run
    max_queue: 100
    batch_timeout_s: 60.0         # unanswered batch -> re-dispatched to another evaluator
    chunks_per_evaluator: 1
    refine_timeout_s: 1800.0
