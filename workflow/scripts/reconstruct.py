"""Rule reconstruct (paper 3.5, Fig 17): SAR height map -> UTM point cloud (LAZ) and DSM
(:func:`saropt.reconstruction.files.reconstruct_files`)."""


def main(snakemake):
    from saropt.reconstruction.files import reconstruct_files

    inp, out = snakemake.input, snakemake.output
    inputs = {k: getattr(inp, k, None) for k in ("height", "valid", "sar_rpc", "optical_rpc", "sar")}
    outputs = {k: getattr(out, k) for k in ("points", "dsm", "summary")}
    reconstruct_files(inputs, outputs, cfg=snakemake.params.cfg, area=snakemake.params.area,
                      cost=snakemake.wildcards.cost)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
