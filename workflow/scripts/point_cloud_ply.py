"""Rule point_cloud_ply: the point cloud as binary PLY for CloudCompare
(:func:`saropt.reconstruction.products.ply_files`)."""


def main(snakemake):
    from saropt.reconstruction.products import ply_files

    ply_files({"points": snakemake.input.points}, {"ply": snakemake.output.ply})


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
