"""The thesis' fitting protocol in numbers (MODEL.md section 6, thesis 4.3-4.4), and the
search settings this project chose: written once here, read by the fitting API, the
command line and the campaigns. How long a particle swims and from when its error counts
are the swim's own protocol (`salamuscle.analysis.DEFAULT_DURATION` and
`DEFAULT_TRANSIENT`): a fit scores its particles as a swim scores its set. A light module
(no numerical imports)."""

# The search `salamuscle fit` runs unless told: CMA-ES with 32 sets per iteration (two
# SIMD blocks of 16, one per core of the 2-core machine) for 450 iterations reaches the
# thesis' best error (0.127) in 17-33 s for every seed of five and ends near 0.118-0.122,
# where the thesis' PSO 200 x 200 takes minutes (docs/fitting.md, "The default search").
OPTIMIZER = "cmaes"
POPULATION = 32  # sets per iteration
ITERATIONS = 450
# The thesis' own protocol (thesis 4.3-4.4), kept for campaigns that reproduce it.
THESIS_OPTIMIZER = "pso"
THESIS_POPULATION = 200
THESIS_ITERATIONS = 200
# The search step: None is the swim's own (`salamuscle.simulate.default_step`, BDF2), so
# that the error a fit stores is the one `swim` prints for the exported set.
SEARCH_DT = None
SEARCH_INTEGRATOR = "bdf2"
LIMIT_PENALTY = 0.0  # the thesis' error, with no penalty for joint stops or slack muscles
STORE = "salamuscle-runs.sqlite"  # the run store's file, in the working folder
