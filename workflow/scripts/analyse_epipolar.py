"""Rule analyse_epipolar (paper 2.2, 3.3; Figs 9-14, 16): SAR-optical epipolar curves
before and after the adjustment (:func:`saropt.epipolar_files.analyse_epipolar_files`)."""


def main(snakemake):
    from saropt.epipolar_files import analyse_epipolar_files

    inp, out = snakemake.input, snakemake.output
    inputs = {k: getattr(inp, k, None) for k in ("sar_rpc", "optical", "optical_adjusted_rpc",
                                                 "sar", "sar_annotation")}
    outputs = {"table": out.table, "summary": out.summary, "figures": out.figures}
    analyse_epipolar_files(inputs, outputs, cfg=dict(snakemake.params.cfg),
                           area=dict(snakemake.params.area))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
