# Schema of the ntg_solve problem files (generated at build time, never committed).
harrier_proto(harrier_ntg_problem_proto ntg_problem.proto)
