"""Rule validate_sar_rpc (target ``validation``): the SAR model and RPC fit on real orbits
(:func:`saropt.sensors.validation.validate_sar_rpc_files`)."""


def main(snakemake):
    from saropt.io.logs import setup_logging
    from saropt.sensors.validation import validate_sar_rpc_files

    setup_logging(snakemake.log[0])
    # outputs are expanded in the order of params.cases
    validate_sar_rpc_files(snakemake.params.resource_dir,
                           {"rpcs": list(snakemake.output.rpcs), "table": snakemake.output.table},
                           cases=list(snakemake.params.cases), cfg=snakemake.params.cfg)


if "snakemake" in globals():
    main(snakemake)  # noqa: F821
