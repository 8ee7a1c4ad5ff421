"""Jobs behind the CLI commands: load inputs, call builders and solvers, write results.

Each job returns plain data (paths, tables) for the CLI to print; none of them parses options.
"""
