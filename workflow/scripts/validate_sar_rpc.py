"""Rule validate_sar_rpc (target ``validation``): the SAR model and RPC fit on real orbits
(:func:`saropt.sensors.validation.validate_sar_rpc_files`)."""


def main(snakemake):
    from saropt.sensors.validation import validate_sar_rpc_files

    # outputs are expanded in the order of params.cases
    validate_sar_rpc_files(snakemake.params.resource_dir,
                           {"rpcs": list(snakemake.output.rpcs), "rpbs": list(snakemake.output.rpbs),
                            "table": snakemake.output.table},
                           cases=list(snakemake.params.cases), cfg=snakemake.params.cfg)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
