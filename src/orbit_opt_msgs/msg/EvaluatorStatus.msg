# Heartbeat of one evaluator on /orbit_opt/evaluator_status: every status_period_s and at the
# start and end of each job (Refine request). The DE manager counts an evaluator as reachable only while
# its heartbeats arrive, and sends again at once a request that a reachable evaluator no
# longer holds and never answered (a request or an answer lost on the network).
builtin_interfaces/Time stamp
string evaluator            # node name
string hostname
uint32 cpus                 # CPUs this process may run on: evaluators of one host share them
builtin_interfaces/Time started   # when this process started: a restart under the same name shows
# requests being computed, "<run_id>/<request_id>" (request_id: EvaluationBatch.batch_id or
# Refine request_id; one counter in the manager)
string[] holding
uint64 batches_done
uint64 rows_done
uint64 jobs_done
uint64 rejected             # requests refused as invalid
float64 rows_per_s          # over the last 10 s
