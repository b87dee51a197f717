"""The built-in cases: each a builder returning a Scene (particles + solver
settings) and an entry of :data:`REGISTRY`, the single list of cases that the
command line (``sphflow scenes``, ``sphflow run NAME``) and the validation
report (``sphflow validate``) are derived from. See :mod:`.case` for what an
entry holds and how a builder declares its parameters."""

from . import channel, dam_break as _dam_break, free_fall as _free_fall, lobovsky as _lobovsky, still_tank as _still_tank
from . import taylor_green as _taylor_green
from . import dam_break_obstacle as _dam_break_obstacle, mesh_obstacle as _mesh_obstacle, sloshing as _sloshing
from . import spheric_test2 as _spheric_test2
from .case import Case, Parameter, ValidationGroup
from .channel import couette, poiseuille
from .dam_break import dam_break
from .dam_break_obstacle import dam_break_obstacle
from .mesh_obstacle import mesh_obstacle
from .sloshing import sloshing
from .spheric_test2 import spheric_test2
from .free_fall import free_fall
from .lobovsky import lobovsky
from .scene import Scene
from .still_tank import still_tank
from .taylor_green import taylor_green

#: Every built-in case by its command-line name, simplest first (the
#: validation report keeps this order).
REGISTRY: dict[str, Case] = {
    case.name: case
    for case in (_still_tank.CASE, _free_fall.CASE, channel.POISEUILLE, channel.COUETTE, _taylor_green.CASE, _dam_break.CASE,
                 _lobovsky.CASE, _dam_break_obstacle.CASE, _sloshing.CASE, _spheric_test2.CASE, _mesh_obstacle.CASE)
}

#: The builders by case name.
BUILDERS = {name: case.builder for name, case in REGISTRY.items()}

__all__ = ["Case", "Parameter", "REGISTRY", "BUILDERS", "Scene", "ValidationGroup", "dam_break", "still_tank", "free_fall",
           "poiseuille", "couette", "taylor_green", "lobovsky", "dam_break_obstacle", "sloshing", "spheric_test2", "mesh_obstacle"]
