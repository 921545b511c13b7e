"""Rule evaluate (paper 3.5, Tables 5-6): distances to the LiDAR's local planes for the
original cloud, the SRTM-filtered cloud and SRTM itself, block by block with the binned
clouds under ``resources.tmpdir`` and the LiDAR binned by rule bin_lidar (:func:`saropt.evaluation.files.evaluate_files`)."""


def main(snakemake):
    from saropt.evaluation.files import evaluate_files

    inp, out = snakemake.input, snakemake.output
    inputs = {k: getattr(inp, k) for k in ("points", "filtered", "lidar", "srtm")}
    if getattr(inp, "lidar_blocks", None):  # rule bin_lidar's store of the area's LiDAR
        inputs["lidar_blocks"] = inp.lidar_blocks
    outputs = {k: getattr(out, k) for k in ("accuracy", "distances", "summary")}
    evaluate_files(inputs, outputs, cfg=snakemake.params.cfg, area=snakemake.params.area,
                   cost=snakemake.wildcards.cost, workers=snakemake.threads,
                   tmp_root=getattr(getattr(snakemake, "resources", None), "tmpdir", None))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
