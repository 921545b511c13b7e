"""Rule preprocess (paper 3.1): both images resampled to pixel_spacing_m on the ground and
cropped to the study sub-scenes, the SAR speckle-filtered, the sensor models and the points
carried along exactly (:func:`saropt.preprocess.files.preprocess_pair`)."""


def main(snakemake):
    from saropt.preprocess.files import preprocess_pair

    preprocess_pair(dict(snakemake.input), dict(snakemake.output),
                    area=dict(snakemake.params.area), cfg=dict(snakemake.params.cfg))


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
