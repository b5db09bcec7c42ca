"""The claims of the paper, one function per claim (or per figure when claims share its runs).

Modules: `rigs` (the simulated test beds, the figures' controllers, run measurements),
`claim` (the Claim row and its parameters), `figures` (the plots), `camera`, `equations`,
`identification`, `rotational`, `instability`, `linear`, `hardware` (the claims by section),
`table` (claims.json and claims.md). `vs_experiments.reproduce` runs them in order.
"""
