# The graph's parameters, one block per node: `ros2 launch orbit_opt_nodes pipeline.launch.py
# params_file:=<this file or your copy>` and `orbit-opt up --params-file FILE` load it (the
# installed copy is the default). Every value here is the node's own default; launch arguments
# and `orbit-opt up` options override them. problem_server and refiner take no parameters.
de_manager:
  ros__parameters:
    max_population: 1000          # requests with a larger DE population are refused
    max_evaluations: 50000000     # population x (generations + 1) x restarts limit per run
    max_queue: 100
    batch_timeout_s: 60.0         # unanswered batch of a live evaluator -> a copy to another
    evaluator_stale_s: 3.0        # no heartbeat for this long: unreachable, its work copied
    request_lost_after_s: 1.0     # heard this long after a break and not holding it: sent again
    request_idle_lost_s: 10.0     # unanswered while its evaluator is idle this long: sent again
    audit_rows: 1                 # random rows checked per evaluator and batch (-1: no audit)
    chunks_per_evaluator: 1       # chunks per evaluator that can compute at once (see below)
    min_request_s: 0.02           # least CPU work [s] per request, once rows' cost is measured
    refine_timeout_s: 1800.0
    candidate_refine_timeout_s: 600.0
    catalogue_wait_s: 10.0        # an unknown problem name waits this long for the problem server
recorder:
  ros__parameters:
    output_dir: runs
    per_session: false     # true: also one session-<time>.mcap with everything
    flush_period_s: 1.0    # at most this much is lost on SIGKILL
# Evaluators run under many names (evaluator_1..N, or -r __node:=<name> on other hosts), and a
# node name in a parameter file cannot hold a wildcard but "/**" (every node): these names are
# the evaluator's alone, so the other nodes ignore them.
/**:
  ros__parameters:
    status_period_s: 0.5   # heartbeat period of an evaluator [s]
