"""The solve: how a Problem's free values are found.

- `jacobian`: the residual's Jacobian by groups of columns that share no row;
- `descent`: Levenberg–Marquardt's damped step from those groups;
- `solvers`: the optimistix solvers a fit can run;
- `programs`: compiled programs, kept within a process and across processes;
- `start`: the starting point (a shininess scan with the colors projected out) and the cost's
  profile along each shininess;
- `rows`: the residual's rows and their Jacobian at physical values, compiled;
- `stationary`: whether a solver's end is a stationary point (on a kink of the cost too);
- `least_squares`: `solve(problem) -> Solution`, the whole solve as one compiled program.
"""

from .._lazy import lazy

__all__ = ["Profile", "RESULT_NAMES", "SOLVERS", "Solution", "SolveError", "config",
           "initial_values", "jacobian", "linearize", "profiles", "solve", "state_of"]
lazy(__name__, {**dict.fromkeys(("RESULT_NAMES", "Solution", "SolveError", "solve", "state_of"),
                                ".least_squares"),
                **dict.fromkeys(("config", "jacobian", "linearize"), ".rows"),
                "SOLVERS": ".solvers",
                **dict.fromkeys(("Profile", "initial_values", "profiles"), ".start")})
