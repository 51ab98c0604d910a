"""umsctl: modelling, control and simulation of Class-II underactuated mechanical systems.

Data flows one way: model (URDF) -> plant -> UMS form -> controller -> simulator -> results
-> plots and viewer. See README.md and docs/ for the conventions.
"""

__version__ = "0.1.0"
