"""tdrg's sweep launcher as a Hydra plugin (Hydra takes launchers from `hydra_plugins` only);
its code is tdrg/run/launcher.py."""
