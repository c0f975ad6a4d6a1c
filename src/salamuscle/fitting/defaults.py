"""The thesis' fitting protocol in numbers (MODEL.md section 6, thesis 4.3-4.4), and the
search settings this project chose: written once here, read by the fitting API, the
command line and the campaigns. How long a particle swims and from when its error counts
are the swim's own protocol (`salamuscle.analysis.DEFAULT_DURATION` and
`DEFAULT_TRANSIENT`): a fit scores its particles as a swim scores its set. A light module
(no numerical imports)."""

POPULATION = 200  # particles per iteration
ITERATIONS = 200
# The search step: first-order at 4 ms ranks fitness like the 0.1 ms reference (Spearman
# 0.995 over 40 Full-box sets, docs/engine.md) at 5-7 times the speed of the default step.
SEARCH_DT = 4e-3  # s
SEARCH_INTEGRATOR = "euler"
LIMIT_PENALTY = 0.0  # the thesis' error, with no penalty for joint stops or slack muscles
STORE = "salamuscle-runs.sqlite"  # the run store's file, in the working folder
