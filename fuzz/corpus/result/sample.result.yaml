spherecal_calibration: 1
setup: eye-to-hand
units: mm
transform:                  # scanner frame into base
  parent: base
  child: scanner
  matrix: [[0.7199820552553428, -0.0007339160166522105, 0.6939922920880133, 1667.7843295416233], [-0.6939925499199345, -0.0001487634484498724, 0.7199821654215215, 668.7174948409414], [-0.0004251657563380312, -0.9999997196183182, -0.0006164392611856704, 1471.9112830945844], [0, 0, 0, 1]]
  translation: [1667.7843295416233, 668.7174948409414, 1471.9112830945844]
  quaternion: [0.6555945493492351, -0.6558862816763625, 0.2648044658599025, -0.2643625677606052]
sphere_center: [-0.0016987701835772095, 25.00004249752518, 145.01809856745928]
residuals:
  calibrate: {count: 20, rms: 0.053124154253513, mean: 0.03691952114257422, max: 0.19316615655000796}
  verify: {count: 10, rms: 0.043938709264834556, mean: 0.03963108446568868, max: 0.07259460992299636}
samples:
  - {scan: scans/000.pcd, role: calibrate, used: true, section_radius: 14.853747669733727, center_scanner: [-2.5900827481938187, -2.089540658585013, -11.778860245287825], residual: 0.023465635315139052, weight: 1, side: -y}
  - {scan: scans/001.pcd, role: calibrate, used: true, section_radius: 11.206042632662715, center_scanner: [3.934516835346698, -9.971188921836037, -9.09324212477175], residual: 0.0286260608704999, weight: 1, side: -y}
  - {scan: scans/002.pcd, role: calibrate, used: true, section_radius: 10.281120561486569, center_scanner: [0.6367940118717677, -10.922388017287158, -4.139717212526017], residual: 0.017949194764035045, weight: 1, side: -y}
  - {scan: scans/003.pcd, role: calibrate, used: true, section_radius: 11.882129136040806, center_scanner: [2.7774387113123717, -9.155053642357872, -15.242458170547009], residual: 0.03958369880390312, weight: 1, side: -y}
  - {scan: scans/004.pcd, role: calibrate, used: true, section_radius: 12.96019117156136, center_scanner: [0.30910676519467956, 7.552049046224671, -2.8008796411793373], residual: 0.034077124258039125, weight: 1, side: +y}
  - {scan: scans/005.pcd, role: calibrate, used: true, section_radius: 14.153633894382539, center_scanner: [1.4499051387646755, -4.967358209731382, -5.368025602121782], residual: 0.015948132977739383, weight: 1, side: -y}
  - {scan: scans/006.pcd, role: calibrate, used: true, section_radius: 13.281067956264026, center_scanner: [0.26434361304610404, 6.97231912214988, 2.5669341552853147], residual: 0.03943969048590886, weight: 1, side: +y}
  - {scan: scans/007.pcd, role: calibrate, used: true, section_radius: 13.97616847729291, center_scanner: [0.03203370946279655, -5.446715954988287, -0.4537867844488752], residual: 0.02549977504108302, weight: 1, side: -y}
  - {scan: scans/008.pcd, role: calibrate, used: true, section_radius: 10.935121768426226, center_scanner: [-4.865210761487265, 10.267575756218744, -7.191597460151705], residual: 0.03260856352888947, weight: 1, side: +y}
  - {scan: scans/009.pcd, role: calibrate, used: true, section_radius: 14.960321335322545, center_scanner: [-1.1312257323007964, 1.0903144243258713, -7.7429469331036715], residual: 0.05412259432225858, weight: 1, side: +y}
  - {scan: scans/010.pcd, role: calibrate, used: true, section_radius: 13.11315463504826, center_scanner: [-2.0290317176482606, -7.28321189567572, -5.2082805212805505], residual: 0.012131582796346765, weight: 1, side: -y}
  - {scan: scans/011.pcd, role: calibrate, used: true, section_radius: 12.635658423243722, center_scanner: [2.61963515898359, -8.08332457662749, -3.368089030752322], residual: 0.038768635682140735, weight: 1, side: -y}
  - {scan: scans/012.pcd, role: calibrate, used: true, section_radius: 10.095098787476822, center_scanner: [-7.135049129478614, -11.094547330607229, -15.668522734564103], residual: 0.02432301268124142, weight: 1, side: -y}
  - {scan: scans/013.pcd, role: calibrate, used: true, section_radius: 15.002434519801191, center_scanner: [2.734614065440848, -0, -17.207140557642038], residual: 0.19316615655000796, weight: 1, side: -y}
  - {scan: scans/014.pcd, role: calibrate, used: true, section_radius: 14.967262202777922, center_scanner: [0.1941728181396374, -0.9904858168067715, -14.959630217401783], residual: 0.007504680017946285, weight: 1, side: -y}
  - {scan: scans/015.pcd, role: calibrate, used: true, section_radius: 14.423421744912718, center_scanner: [-1.0748657691292363, -4.118847553427898, -8.269749365717466], residual: 0.014101876640880227, weight: 1, side: -y}
  - {scan: scans/016.pcd, role: calibrate, used: true, section_radius: 6.733780348180871, center_scanner: [2.233299968204999, 13.4035891544934, 7.608444468705618], residual: 0.01264327461441534, weight: 1, side: +y}
  - {scan: scans/017.pcd, role: calibrate, used: true, section_radius: 14.988407529390843, center_scanner: [0.23622095226302933, 0.5896098141142947, -15.562514035642037], residual: 0.0584987353747994, weight: 1, side: +y}
  - {scan: scans/018.pcd, role: calibrate, used: true, section_radius: 14.62971377317099, center_scanner: [-0.9555320737908066, -3.3123216804970887, -4.544506766231174], residual: 0.03452856830390519, weight: 1, side: -y}
  - {scan: scans/019.pcd, role: calibrate, used: true, section_radius: 8.414436532154497, center_scanner: [5.898337251837902, -12.417618847683473, -9.9966179620556], residual: 0.0314034298223055, weight: 1, side: -y}
  - {scan: scans/020.pcd, role: verify, used: false, section_radius: 13.779966438305527, center_scanner: [4.165660427606018, 5.925582246427206, -15.20105400549445], residual: 0.03324205056278709, weight: 0, side: +y, reason: "verify sample"}
  - {scan: scans/021.pcd, role: verify, used: false, section_radius: 14.923423475572726, center_scanner: [-0.32407071246591485, 1.5137475908238027, -13.97020983704989], residual: 0.054238332446782236, weight: 0, side: +y, reason: "verify sample"}
  - {scan: scans/022.pcd, role: verify, used: false, section_radius: 14.983125376971982, center_scanner: [2.2245676714044422, -0.7113043919013898, -10.827745026890268], residual: 0.07259460992299636, weight: 0, side: -y, reason: "verify sample"}
  - {scan: scans/023.pcd, role: verify, used: false, section_radius: 14.991233801667535, center_scanner: [-0.5624389698022207, -0.5127466272348729, -3.2188355917347247], residual: 0.030512819383245956, weight: 0, side: -y, reason: "verify sample"}
  - {scan: scans/024.pcd, role: verify, used: false, section_radius: 12.022482475015215, center_scanner: [-2.7021916537688955, 8.969945102281955, -7.3501341977024], residual: 0.06910609512368676, weight: 0, side: +y, reason: "verify sample"}
  - {scan: scans/025.pcd, role: verify, used: false, section_radius: 14.549776007576147, center_scanner: [0.7649571051551715, -3.64746735823112, -12.497995620032807], residual: 0.03844367746032672, weight: 0, side: -y, reason: "verify sample"}
  - {scan: scans/026.pcd, role: verify, used: false, section_radius: 9.19457944397779, center_scanner: [-1.1005807436361366, 11.851569889612982, -10.830991692889624], residual: 0.040055502207081865, weight: 0, side: +y, reason: "verify sample"}
  - {scan: scans/027.pcd, role: verify, used: false, section_radius: 14.713074234888358, center_scanner: [1.5805484118985318, 2.9198367349330256, -17.56922781688352], residual: 0.026209224131275907, weight: 0, side: +y, reason: "verify sample"}
  - {scan: scans/028.pcd, role: verify, used: false, section_radius: 13.533580105781597, center_scanner: [-2.5111596222671357, -6.468555443094893, -4.1944879248026465], residual: 0.014496718978661885, weight: 0, side: -y, reason: "verify sample"}
  - {scan: scans/029.pcd, role: verify, used: false, section_radius: 7.750772465344766, center_scanner: [2.3927772286243423, -12.84233336237825, 7.285214130479752], residual: 0.01741181444004203, weight: 0, side: -y, reason: "verify sample"}
method: best
sphere_center_estimated: true
leave_one_out: {mean: 0.04218755706364341, max: 0.1946993588176167}
uncertainty:                # one standard deviation
  translation_mm: [0.011503196322589069, 0.013173445229400877, 0.00997935687799053]
  rotation_deg: [0.037046780141598415, 0.03444810981388, 0.03882519531268849]
  sphere_center_mm: [0.008851176326591818, 0.00985496036251886, 0.014215052128149021]
condition_number: 58.9972181073776
tool_version: 0.1.0
dataset: samples/paper-eye-to-hand/dataset.yaml
