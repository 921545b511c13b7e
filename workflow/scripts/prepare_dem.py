"""Rule prepare_dem (real areas): the user's DEM (products.srtm / products.dem, in
products.dem_vertical_datum) as ellipsoidal heights on its own grid, the DEM every later
rule reads (:func:`saropt.io.dem.write_ellipsoidal_dem`)."""


def main(snakemake):
    from saropt.io.dem import write_ellipsoidal_dem

    write_ellipsoidal_dem(snakemake.input.dem, snakemake.output.dem,
                          vertical_datum=snakemake.params.vertical_datum)


if "snakemake" in globals():
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)  # noqa: F821
