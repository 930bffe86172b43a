"""The add-on tests: run_addon.py runs inside Blender (it imports bpy), not under pytest."""

collect_ignore = ["run_addon.py"]
