"""Command implementations that sit above every other layer, beside :mod:`sb3_wsis.cli`.

A command lives here when it combines pieces no lower package may import together:
:mod:`~sb3_wsis.commands.eval` (``wsis eval``) plays either a baseline of
:mod:`sb3_wsis.controllers` or a saved policy of :mod:`sb3_wsis.hierarchical`, through
:mod:`sb3_wsis.evaluation`, which sits below the saved policies. Commands that use only their
own package and lower ones stay there (``wsis train`` in :mod:`sb3_wsis.training`, ``wsis plot``
in :mod:`sb3_wsis.plotting`, ``wsis reproduce`` in :mod:`sb3_wsis.reproduce`).
"""
