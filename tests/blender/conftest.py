"""The add-on tests: run_addon.py and make_assets.py run inside Blender (they import bpy),
not under pytest."""

collect_ignore = ["run_addon.py", "make_assets.py"]
