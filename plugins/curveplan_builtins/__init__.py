"""curveplan's built-in plugins: the one list of them, :data:`PLUGINS`.

curveplan registers each module below with the same ``PluginManager.register`` call that registers a
third-party plugin, under the module's last name (``"gwo"``), which is what ``[plugins] disable`` and
``CURVEPLAN_DISABLE_PLUGINS`` take. The modules use only curveplan's public API.
"""

#: The built-in plugin modules, in registration order.
PLUGINS = (
    "curveplan_builtins.basic_obstacles",
    "curveplan_builtins.curve_regions",
    "curveplan_builtins.solids",
    "curveplan_builtins.scenarios",
    "curveplan_builtins.maps",
    "curveplan_builtins.manipulator",
    "curveplan_builtins.paths.bezier",
    "curveplan_builtins.paths.bspline",
    "curveplan_builtins.paths.polynomial",
    "curveplan_builtins.checkers.analytic",
    "curveplan_builtins.checkers.shapely_checker",
    "curveplan_builtins.checkers.fcl_checker",
    "curveplan_builtins.checkers.trimesh_checker",
    "curveplan_builtins.optimizers.ga",
    "curveplan_builtins.optimizers.gwo",
    "curveplan_builtins.optimizers.hybrid",
    "curveplan_builtins.optimizers.de",
    "curveplan_builtins.optimizers.cma_es",
    "curveplan_builtins.optimizers.random_search",
    "curveplan_builtins.optimizers.ompl_planner",
    "curveplan_builtins.constraints.death",
    "curveplan_builtins.constraints.graded",
    "curveplan_builtins.paper",
)
