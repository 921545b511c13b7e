"""Rule fit_sar_rpc (paper 2.1, 3.2, Table 2): terrain-independent RPCs of the SAR image
(:func:`saropt.sensors.rpcfit_files.fit_sar_rpc_files`)."""


def main(snakemake):
    from saropt.sensors.rpcfit_files import fit_sar_rpc_files

    out = snakemake.output
    fit_sar_rpc_files({"annotation": snakemake.input.annotation, "sar": snakemake.input.sar},
                      {"rpc_json": out.rpc_json, "rpb": out.rpb, "table2": out.table2,
                       "summary": out.summary, "vrt": out.vrt},
                      cfg=snakemake.params.cfg, area=dict(snakemake.params.area))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
