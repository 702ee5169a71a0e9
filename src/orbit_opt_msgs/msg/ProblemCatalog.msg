TransferProblem[] problems
