# chain_drive with map-based efficiency (the paper's conclusions, first
# point): the reference pair's efficiency map, shifted to the fitted
# sprockets by the teeth terms of eq. 8.  Every parameter not given here
# keeps its default (params/chain_drive.yaml holds the same defaults).
#
# efficiency_map_16_40.csv is tabulated from eq. 8 as a stand-in for a
# measured map (regenerate with the command in its first lines); replace
# it with bench or multibody data for your own chain.
/**:
  ros__parameters:
    model:
      efficiency_source: map
      efficiency_map_file: efficiency_map_16_40.csv   # relative to this file
