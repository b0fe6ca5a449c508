"""Study scripts on top of the damper and the quarter car; the ``qcar`` command line.

Each study is a compute function returning a documented result, plot functions that take an
optional matplotlib ``ax`` (Agg, never shown) and a writer; the CLI only parses, calls and
saves.
"""
