"""Rule adjust_optical_rpc (paper 2.3, 3.4; Tables 3-4, Fig 15): optical RPC block
adjustment to the fixed SAR (:func:`saropt.adjustment.pair.adjust_pair`)."""


def main(snakemake):
    from saropt.adjustment.pair import adjust_pair

    inp, out = snakemake.input, snakemake.output
    inputs = {k: getattr(inp, k, None) for k in ("sar_rpc", "sar", "optical", "tie_points",
                                                 "check_points", "lidar", "srtm", "truth")}
    outputs = {k: getattr(out, k) for k in ("rpc_json", "rpb", "table3", "table4", "summary",
                                            "figure", "vrt")}
    adjust_pair(inputs, outputs, dict(snakemake.params.cfg), dict(snakemake.params.area))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
