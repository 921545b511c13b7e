"""Rule orthorectify: the SAR and optical orthoimages on the area's UTM grid
(:func:`saropt.reconstruction.ortho_files.ortho_files`)."""


def main(snakemake):
    from saropt.reconstruction.ortho_files import ortho_files

    ortho_files(dict(snakemake.input.items()), dict(snakemake.output.items()),
                spacing_m=snakemake.params.spacing_m)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
