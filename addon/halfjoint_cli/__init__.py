"""The ``scripts/halfjoint`` command line: bpy-free launchers, one module per subcommand.

Each subcommand module has ``add_parser(subparsers)`` and ``run(args) -> exit code``; the
parts that need Blender run inside ``blender --background`` (e.g. blender_bake.py).
"""
