recorder:
  ros__parameters:
    output_dir: runs
    per_session: false     # true: also one session-<time>.mcap with everything
    flush_period_s: 1.0    # at most this much is lost on SIGKILL
