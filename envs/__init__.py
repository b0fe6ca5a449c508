"""The MuJoCo world: quarter-car simulator, roads, ride measurements, gym env, controllers.

Empty until the quarter car lands (issue 3); the package exists so that the project's
layout and its one-way dependency arrows (damper <- envs <- studies) are fixed from the start.
"""
