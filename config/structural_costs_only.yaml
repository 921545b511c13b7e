# Overrides config/config.yaml to run the structural costs alone (issue 15: re-measuring
# them after a change of the descriptor without rerunning census / MI):
#   snakemake --cores 2 --configfile config/config.yaml config/structural_costs_only.yaml
matching:
  costs: [structural, structural_census]
