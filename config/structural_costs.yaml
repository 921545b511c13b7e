# Overrides config/config.yaml to run every cost, the structural ones included (issue 15):
#   snakemake --cores 2 --configfile config/config.yaml config/structural_costs.yaml
# (about 18 min on 2 cores for both areas when measured, Dec 20 2026)
matching:
  costs: [census, mi, mi_census, structural, structural_census]
