"""curveplan's built-in plugins.

Each module is a plugin registered exactly as a third-party plugin is (see ``curveplan.manager``); they use
only curveplan's public API.
"""
