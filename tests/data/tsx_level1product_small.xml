<?xml version="1.0" encoding="UTF-8"?>
<!-- Hand-made test annotation in the layout of the TerraSAR-X L1B main annotation
     (TX-GS-DD-3302 "level1Product"); the orbit is a circular Keplerian orbit, not real. -->
<level1Product>
  <generalHeader>
    <mission>TSX-1</mission>
  </generalHeader>
  <productInfo>
    <missionInfo>
      <mission>TSX-1</mission>
      <orbitDirection>DESCENDING</orbitDirection>
    </missionInfo>
    <acquisitionInfo>
      <sensor>SAR</sensor>
      <imagingMode>SL</imagingMode>
      <lookDirection>LEFT</lookDirection>
      <polarisationMode>SINGLE</polarisationMode>
      <polarisationList>
        <polLayer>VV</polLayer>
      </polarisationList>
    </acquisitionInfo>
    <productVariantInfo>
      <productType>SSC______SL_S_SRA</productType>
      <productVariant>SSC</productVariant>
    </productVariantInfo>
    <imageDataInfo>
      <imageRaster>
        <numberOfRows>100</numberOfRows>
        <numberOfColumns>200</numberOfColumns>
        <rowSpacing units="s">6.0e-09</rowSpacing>
        <columnSpacing units="s">1.5e-04</columnSpacing>
      </imageRaster>
    </imageDataInfo>
    <sceneInfo>
      <sceneID>hand-made</sceneID>
      <start>
        <timeUTC>2015-06-01T05:00:00.000000Z</timeUTC>
      </start>
      <stop>
        <timeUTC>2015-06-01T05:00:00.014850Z</timeUTC>
      </stop>
      <rangeTime>
        <firstPixel>3.9e-03</firstPixel>
        <lastPixel>3.901194e-03</lastPixel>
      </rangeTime>
      <sceneAverageHeight>500.0</sceneAverageHeight>
    </sceneInfo>
  </productInfo>
  <productComponents>
    <imageData layerIndex="1">
      <polLayer>VV</polLayer>
      <file>
        <location>
          <filename>IMAGE_VV_SRA_spot_001.cos</filename>
        </location>
      </file>
    </imageData>
  </productComponents>
  <platform>
    <orbit>
      <orbitHeader>
        <numStateVectors>10</numStateVectors>
      </orbitHeader>
      <stateVec num="1" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T04:59:15.000000Z</timeUTC>
        <posX>1890227.712</posX>
        <posY>-4536082.817</posY>
        <posZ>4832447.030</posZ>
        <velX>-3622.531757</velX>
        <velY>4171.018959</velY>
        <velZ>5332.184126</velZ>
      </stateVec>
      <stateVec num="2" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T04:59:25.000000Z</timeUTC>
        <posX>1853919.122</posX>
        <posY>-4494072.084</posY>
        <posZ>4885473.612</posZ>
        <velX>-3639.098301</velX>
        <velY>4231.046771</velY>
        <velZ>5273.024717</velZ>
      </stateVec>
      <stateVec num="3" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T04:59:35.000000Z</timeUTC>
        <posX>1817447.507</posX>
        <posY>-4451463.512</posY>
        <posZ>4937905.384</posZ>
        <velX>-3655.136528</velX>
        <velY>4290.585476</velY>
        <velZ>5213.223313</velZ>
      </stateVec>
      <stateVec num="4" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T04:59:45.000000Z</timeUTC>
        <posX>1780818.157</posX>
        <posY>-4408262.032</posY>
        <posZ>4989735.963</posZ>
        <velX>-3670.645213</velX>
        <velY>4349.627085</velY>
        <velZ>5152.787195</velZ>
      </stateVec>
      <stateVec num="5" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T04:59:55.000000Z</timeUTC>
        <posX>1744036.372</posX>
        <posY>-4364472.654</posY>
        <posZ>5040959.037</posZ>
        <velX>-3685.623206</velX>
        <velY>4408.163667</velY>
        <velZ>5091.723721</velZ>
      </stateVec>
      <stateVec num="6" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T05:00:05.000000Z</timeUTC>
        <posX>1707107.465</posX>
        <posY>-4320100.468</posY>
        <posZ>5091568.371</posZ>
        <velX>-3700.069435</velX>
        <velY>4466.187353</velY>
        <velZ>5030.040326</velZ>
      </stateVec>
      <stateVec num="7" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T05:00:15.000000Z</timeUTC>
        <posX>1670036.759</posX>
        <posY>-4275150.643</posY>
        <posZ>5141557.802</posZ>
        <velX>-3713.982901</velX>
        <velY>4523.690331</velY>
        <velZ>4967.744520</velZ>
      </stateVec>
      <stateVec num="8" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T05:00:25.000000Z</timeUTC>
        <posX>1632829.586</posX>
        <posY>-4229628.423</posY>
        <posZ>5190921.245</posZ>
        <velX>-3727.362684</velX>
        <velY>4580.664855</velY>
        <velZ>4904.843887</velZ>
      </stateVec>
      <stateVec num="9" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T05:00:35.000000Z</timeUTC>
        <posX>1595491.287</posX>
        <posY>-4183539.133</posY>
        <posZ>5239652.689</posZ>
        <velX>-3740.207937</velX>
        <velY>4637.103239</velY>
        <velZ>4841.346086</velZ>
      </stateVec>
      <stateVec num="10" maneuver="false" qualInd="0">
        <timeUTC>2015-06-01T05:00:45.000000Z</timeUTC>
        <posX>1558027.212</posX>
        <posY>-4136888.171</posY>
        <posZ>5287746.202</posZ>
        <velX>-3752.517892</velX>
        <velY>4692.997861</velY>
        <velZ>4777.258847</velZ>
      </stateVec>
    </orbit>
  </platform>
  <instrument>
    <radarParameters>
      <centerFrequency>9.65e+09</centerFrequency>
    </radarParameters>
  </instrument>
</level1Product>
